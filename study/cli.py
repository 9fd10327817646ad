"""Command line: ``python -m study <command>``; ``python -m study --help`` lists the commands.

Bad input (an unreadable or invalid campaign, a run directory that holds another run, an unusable scheduler)
prints one message naming the file and the key and exits with status 2 before anything is written. A run that
stops early prints one line saying what happened and the command that continues it: Ctrl-C exits with 130, a
lost cluster or a programming error in an evaluation with 1 (the traceback is in ``run.log``), a run in which
every design failed with 3. A run whose results are complete but whose report could not be drawn exits with 4
(the message says so, the traceback is appended to ``run.log``; ``python -m study report RUN`` rebuilds it).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_ALL_FAILED = 3
EXIT_REPORT_FAILED = 4
EXIT_INTERRUPTED = 130


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m study", description="Multi-objective design studies of vehicle suspensions."
    )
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
        p.add_argument("--scheduler", help="dask scheduler address, or 'local' to start a LocalCluster")
        p.add_argument(
            "--resume",
            action="store_true",
            help="continue an interrupted run (or replay a finished one); the default when the directory holds a "
            "run of the same campaign and key",
        )
        p.add_argument("--restart", action="store_true", help="start over in place a run whose campaign or key changed")
        p.add_argument("--cache", type=Path, help="shared evaluation cache directory (overrides [output] cache)")
        p.add_argument("--no-cache", action="store_true", help="use no shared evaluation cache")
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
    val = commands.add_parser("validate", help="check campaign files without running them")
    val.add_argument("campaigns", type=Path, nargs="+")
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
    args = [a for a in argv if a not in ("--resume", "--restart")]
    return shlex.join(["python", "-m", "study", *args, "--resume"])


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
    from .engine import AllDesignsFailed
    from .observers import ReplayMismatch
    from .parallel import ChunkTimeout, ClusterLost, WorkerLost
    from .report import ReportError

    try:
        run_batch(
            paths,
            out=args.out,
            n_jobs=args.n_jobs,
            backend=args.backend,
            report=not args.no_report,
            restart=args.restart,
            scheduler=args.scheduler,
            cache=False if args.no_cache else args.cache,
            chunk_timeout=args.chunk_timeout,
            progress="lines" if args.no_progress else "auto",
            _per_campaign=per_campaign,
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
    except ReplayMismatch as error:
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
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(argv)
    try:
        return _main(args, argv)
    except KeyboardInterrupt:
        print("\ninterrupted before the run started; nothing was written", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(args: argparse.Namespace, argv: list[str]) -> int:
    if args.command in ("run", "batch", "validate"):
        from .campaign import CampaignError, load_campaign
        from .engine import RunError
        from .store import StoreError

        try:
            if args.command == "validate":
                from .plan import check_campaign

                for path in args.campaigns:
                    c = load_campaign(path)
                    check_campaign(c)  # references evaluated, bounds resolved: what a run would refuse
                    print(
                        f"{path}: valid {c.kind} campaign {c.name!r}: {len(c.variables)} variables, "
                        f"{len(c.objectives)} objectives, {len(c.constraints)} constraints"
                    )
                return 0
            if args.command == "run":
                return _run(args, argv, [args.campaign], per_campaign=False)
            return _run(args, argv, list(args.campaigns), per_campaign=True)
        except (CampaignError, RunError, StoreError) as error:
            print(f"error: {error}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.command == "report":
        from .report import report_command

        return report_command(args.run_dirs)
    if args.command == "export":
        from .results import export_csv

        for directory in args.run_dirs:
            try:
                path = export_csv(directory)
            except FileNotFoundError as error:
                print(f"error: {error}", file=sys.stderr)
                return EXIT_BAD_INPUT
            print(f"{directory}: wrote {path}")
        return 0
    if args.command == "compare":
        from .compare import CompareError, build_comparison

        try:
            paths = build_comparison(args.run_dirs, args.out, args.scenarios)
        except CompareError as error:
            print(f"error: {error}", file=sys.stderr)
            return EXIT_BAD_INPUT
        print(f"compared {len(args.run_dirs)} runs: wrote {paths[-1]} and {len(paths) - 1} figures")
        return 0
    if args.command == "reproduce":
        from .reproduce import reproduce

        return reproduce(args.out, arb=args.arb_convention, reading=args.original_reading)
    if args.command == "convergence":
        from .convergence import main as convergence

        return convergence(args.configuration)
    raise AssertionError(args.command)


if __name__ == "__main__":
    sys.exit(main())
