"""Command line: ``python -m study <command>``; ``python -m study --help`` lists the commands.

Bad input (an unreadable or invalid campaign, a run directory that holds another run or an unreadable file, a
symbolic link inside a run directory, an unusable scheduler, contradictory options) prints one line naming the
file and the key and exits with status 2, for every command, before anything is written; ``validate`` checks
what ``run`` checks and reports every bad file of its list. A run that stops early prints one line saying what
happened and the command that continues it (with the interpreter that ran this one): Ctrl-C, at any moment,
exits with 130, a lost cluster or a programming error in an evaluation with 1 (the traceback is in
``run.log``), a run in which every design failed with 3.
A run whose results are complete but whose report could not be drawn exits with 4 (the message says so, the
traceback is appended to ``run.log``; ``report RUN`` rebuilds it).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_ALL_FAILED = 3
EXIT_REPORT_FAILED = 4
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2, as every bad input)."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"error: {self.prog}: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m study", description="Multi-objective design studies of vehicle suspensions.")
    commands = parser.add_subparsers(dest="command", required=True)

    def execution(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--n-jobs",
            type=_n_jobs,
            help="worker processes, or 'auto': the cores, where the evaluations pay for them (overrides the "
            "campaign's [execution] n_jobs)",
        )
        p.add_argument(
            "--chunk-timeout",
            type=float,
            help="seconds a chunk of designs may take before the run stops (a stalled worker; default: derived "
            "from the measured chunk cost)",
        )
        p.add_argument("--backend", choices=("loky", "dask"), help="worker pool (overrides [execution] backend)")
        p.add_argument(
            "--scheduler",
            help="dask scheduler address (tcp://HOST:PORT, tls://HOST:PORT), or 'local' to start a LocalCluster; "
            "the only way besides dask's configuration (DASK_SCHEDULER_ADDRESS) to name a non-loopback one",
        )
        p.add_argument("--tls-ca-file", help="CA certificate of a tls:// dask cluster (docs/safety.md)")
        p.add_argument("--tls-cert", help="client certificate for a tls:// dask cluster")
        p.add_argument("--tls-key", help="client private key (if not in --tls-cert)")
        again = p.add_mutually_exclusive_group()
        again.add_argument(
            "--resume",
            action="store_true",
            help="continue an interrupted run (or replay a finished one); the default when the directory holds a "
            "run of the same campaign and key",
        )
        again.add_argument(
            "--restart", action="store_true", help="start over in place a run whose campaign or key changed"
        )
        cache = p.add_mutually_exclusive_group()
        cache.add_argument(
            "--cache",
            type=Path,
            help="shared evaluation cache directory (overrides [output] cache; with --out, the only way to have one)",
        )
        cache.add_argument("--no-cache", action="store_true", help="use no shared evaluation cache")
        p.add_argument("--no-progress", action="store_true", help="plain log lines even on a terminal")
        p.add_argument(
            "--no-report", action="store_true", help="skip writing report/ (python -m study report DIR later)"
        )

    run = commands.add_parser("run", help="run one campaign")
    run.add_argument("campaign", type=Path)
    run.add_argument("--out", type=Path, help="run directory (default: the campaign's [output] directory)")
    execution(run)
    batch = commands.add_parser("batch", help="run several campaigns side by side, sharing workers and the cache")
    batch.add_argument("campaigns", type=Path, nargs="+")
    batch.add_argument("--out", type=Path, help="parent directory; each run goes to OUT/<campaign name>")
    execution(batch)
    export = commands.add_parser(
        "export", help="write RUN_DIR/evaluations.csv from RUN_DIR/evaluations.parquet (runs of any size)"
    )
    export.add_argument("run_dirs", type=Path, nargs="+")
    report = commands.add_parser("report", help="(re)build RUN_DIR/report from a saved run")
    report.add_argument("run_dirs", type=Path, nargs="+")
    cmp = commands.add_parser("compare", help="compare finished runs: fronts, radar and changes against the ACS")
    cmp.add_argument("run_dirs", type=Path, nargs="+")
    cmp.add_argument("--out", type=Path, required=True, help="output directory (report.pdf, PNGs, data/*.csv)")
    cmp.add_argument(
        "--scenarios",
        type=Path,
        metavar="CAMPAIGN",
        help="also evaluate each run's selected designs at the operating points of this scenario campaign",
    )
    val = commands.add_parser(
        "validate", help="check campaign files as run would (directories, cache, scheduler), without running them"
    )
    val.add_argument("campaigns", type=Path, nargs="+")
    val.add_argument("--out", type=Path, help="run directory to check (one campaign: as run --out)")
    execution(val)
    rep = commands.add_parser(
        "reproduce", help="evaluate the paper's three configurations and compare with every printed number"
    )
    rep.add_argument("--out", default="reports/reproduction", help="output directory (default: reports/reproduction)")
    rep.add_argument(
        "--arb-convention",
        choices=("paper_lever", "torsion_bar"),
        default="paper_lever",
        help="anti-roll bar convention of the ACS rows of modes.csv and indexes.csv",
    )
    rep.add_argument(
        "--original-reading",
        choices=("adopted_ratios", "appendix2_rod"),
        default="adopted_ratios",
        help="reading of Appendix 2's D_B for the original APR-IHPS",
    )
    conv = commands.add_parser("convergence", help="print every index against grid density and band")
    conv.add_argument("--configuration", choices=("acs", "apr_ihps_original", "apr_ihps_optimized"), default="acs")
    return parser


def _resume_hint(argv: list[str]) -> str:
    """The command that continues this one: the same interpreter (a venv's python), arguments and --resume."""
    args = [a for a in argv if a not in ("--resume", "--restart")]
    return shlex.join([sys.executable, "-m", "study", *args, "--resume"])


def _plan_options(args: argparse.Namespace) -> dict:
    """The keyword arguments of :func:`study.campaign.plan.plan_batch` that the execution options give; contradictory
    ones are a :class:`~study.campaign.parse.CampaignError`."""
    from .campaign.parse import CampaignError

    if args.scheduler and args.backend == "loky":
        raise CampaignError("--scheduler is for --backend dask; --backend loky runs no scheduler")
    security = None
    if args.tls_ca_file or args.tls_cert or args.tls_key:
        from .campaign.cluster import make_security

        security = make_security(args.tls_ca_file, args.tls_cert, args.tls_key)
    return {
        "n_jobs": args.n_jobs,
        "backend": args.backend,
        "scheduler": args.scheduler,
        "cache": False if args.no_cache else args.cache,
        "restart": args.restart,
        "security": security,
    }


def _n_jobs(text: str) -> int | str:
    if text == "auto":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not 'auto' or an integer") from None


def _run(args: argparse.Namespace, argv: list[str], paths: list[Path], per_campaign: bool) -> int:
    """``run`` and ``batch``: :func:`study.api.run_batch`, its exceptions as one line and an exit status."""
    from .api import RunStopped, run_batch
    from .campaign.parse import CampaignError
    from .execution.engine import AllDesignsFailed, RunError
    from .execution.observers import ReplayMismatch
    from .execution.parallel import ChunkTimeout, ClusterLost, WorkerLost
    from .execution.store import StoreError
    from .report.pages import ReportError

    options = _plan_options(args)  # contradictory options are bad input before anything starts
    try:
        run_batch(
            paths,
            out=args.out,
            report=not args.no_report,
            chunk_timeout=args.chunk_timeout,
            progress="lines" if args.no_progress else "auto",
            _per_campaign=per_campaign,
            **options,
        )
    except KeyboardInterrupt:
        print(f"\ninterrupted; continue with: {_resume_hint(argv)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ClusterLost as error:
        print(f"error: the dask cluster was lost ({error}); continue with: {_resume_hint(argv)}", file=sys.stderr)
        return 1
    except (WorkerLost, ChunkTimeout) as error:
        print(f"error: {error}; continue with: {_resume_hint(argv)}", file=sys.stderr)
        return 1
    except (ReplayMismatch, CampaignError, RunError, StoreError) as error:  # a damaged or unsafe directory
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except AllDesignsFailed as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_ALL_FAILED
    except ReportError as error:
        print(error.message(), file=sys.stderr)
        return EXIT_REPORT_FAILED
    except RunStopped as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    import signal

    argv = sys.argv[1:] if argv is None else list(argv)
    command = None
    try:
        args = _parser().parse_args(argv)
        command = args.command
        return _main(args, argv)
    except KeyboardInterrupt:
        if threading_main():
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C does not cut this line in two
        if command in ("run", "batch"):
            print("\ninterrupted before the run started; nothing was written", file=sys.stderr)
        else:
            print("\ninterrupted (every file written so far is whole: each is written atomically)", file=sys.stderr)
        return EXIT_INTERRUPTED


def threading_main() -> bool:
    """Whether this is the main thread (the only one that may set a signal handler)."""
    import threading

    return threading.current_thread() is threading.main_thread()


def _bad_file_errors() -> tuple[type[BaseException], ...]:
    """What reading a damaged or unreadable run file raises (report, export, compare): each is one line."""
    from .campaign.parse import CampaignError
    from .common.results import RunFileError, unreadable_file_errors

    return (RunFileError, *unreadable_file_errors(), CampaignError)


def _naming_errors() -> tuple[type[BaseException], ...]:
    """The errors whose message names the file already."""
    from .campaign.parse import CampaignError
    from .common.results import RunFileError
    from .report.compare import CompareError

    return CampaignError, CompareError, RunFileError


def _one_line(error: BaseException) -> str:
    """The message of a bad-input error on one line (a library's error with its type name)."""
    text = " ".join(str(error).split())
    return text if isinstance(error, _naming_errors()) else f"{type(error).__name__}: {text}"


def _validate(args: argparse.Namespace) -> int:
    """``validate``: for every file, what ``run FILE`` checks (plan: campaign, references, bounds, directory,
    cache, scheduler; and that no run holds the directory); every bad file is reported."""
    from .campaign.parse import CampaignError
    from .campaign.plan import plan_batch
    from .common.safety import lock_is_held

    bad = 0
    for path in args.campaigns:
        try:
            plan = plan_batch([path], out=args.out, per_campaign_out=False, **_plan_options(args))
            rp = plan.runs[0]
            if lock_is_held(rp.directory):
                raise CampaignError(
                    f"{rp.directory}: is in use by another run; wait for it to end or choose another --out"
                )
        except CampaignError as error:
            print(f"error: {error}", file=sys.stderr)
            bad += 1
            continue
        c = rp.campaign
        print(
            f"{path}: valid {c.kind} campaign {c.name!r}: {len(c.variables)} variables, "
            f"{len(c.objectives)} objectives, {len(c.constraints)} constraints; run directory {rp.directory} "
            f"({rp.state})"
        )
    if bad and len(args.campaigns) > 1:
        print(f"{bad} of {len(args.campaigns)} campaign files refused", file=sys.stderr)
    return EXIT_BAD_INPUT if bad else 0


def _main(args: argparse.Namespace, argv: list[str]) -> int:
    if args.command in ("run", "batch", "validate"):
        from .campaign.parse import CampaignError
        from .execution.engine import RunError
        from .execution.store import StoreError

        try:
            if args.command == "validate":
                if args.out is not None and len(args.campaigns) > 1:
                    raise CampaignError("validate --out: takes one campaign file (a run directory holds one run)")
                return _validate(args)
            if args.command == "run":
                return _run(args, argv, [args.campaign], per_campaign=False)
            return _run(args, argv, list(args.campaigns), per_campaign=True)
        except (CampaignError, RunError, StoreError) as error:
            print(f"error: {error}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.command in ("report", "export", "compare"):
        from .report.compare import CompareError

        bad = (*_bad_file_errors(), CompareError)
        if args.command == "compare":
            from .common.safety import check_output_directory

            try:
                check_output_directory(args.out, "compare --out")
                paths = build_comparison_cli(args)
            except bad as error:
                print(f"error: {_one_line(error)}", file=sys.stderr)
                return EXIT_BAD_INPUT
            print(f"compared {len(args.run_dirs)} runs: wrote {paths[-1]} and {len(paths) - 1} figures")
            return 0
        failed_reports: list[tuple[Path, BaseException]] = []
        for directory in args.run_dirs:
            try:
                if args.command == "report":
                    from .execution.vectorised import evaluate_designs
                    from .report.pages import build_report, log_report_failure

                    try:
                        paths = build_report(directory, evaluate=evaluate_designs)
                    except bad:
                        raise
                    except Exception as error:  # the run is complete; only its report failed
                        log_report_failure(Path(directory), error)
                        failed_reports.append((Path(directory), error))
                        continue
                    message = f"wrote {paths[-1]} and {len(paths) - 1} figures"
                else:
                    from .common.results import export_csv
                    from .common.safety import check_run_directory

                    check_run_directory(directory)
                    message = f"wrote {export_csv(directory)}"
            except bad as error:
                text = _one_line(error)
                named = isinstance(error, _naming_errors())  # messages that name the file already
                print(f"error: {text if named else f'{directory}: {text}'}", file=sys.stderr)
                return EXIT_BAD_INPUT
            print(f"{directory}: {message}")
        if failed_reports:
            from .report.pages import ReportError

            print(ReportError(failed_reports).message(), file=sys.stderr)
            return EXIT_REPORT_FAILED
        return 0
    if args.command == "reproduce":
        from .reproduce import reproduce

        return reproduce(args.out, arb=args.arb_convention, reading=args.original_reading)
    if args.command == "convergence":
        from .convergence import main as convergence

        return convergence(args.configuration)
    raise AssertionError(args.command)


def build_comparison_cli(args: argparse.Namespace) -> list[Path]:
    """``compare``: the runs, checked (none may be the output directory), compared into ``--out``."""
    from .report.compare import CompareError, build_comparison

    out = os.path.abspath(args.out)
    for d in args.run_dirs:
        if os.path.abspath(d) == out:
            raise CompareError(f"compare --out: {args.out} is one of the runs compared; choose another directory")
    return build_comparison(args.run_dirs, args.out, args.scenarios)


if __name__ == "__main__":
    sys.exit(main())
