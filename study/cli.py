"""Command line: ``python -m study <command>``; ``python -m study --help`` lists the commands.

Bad input (an unreadable or invalid campaign, a run directory that holds another run) prints one message
naming the file and the key and exits with status 2 before anything is written.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

__all__ = ["main"]

EXIT_BAD_INPUT = 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m study", description="Multi-objective design studies of vehicle suspensions."
    )
    commands = parser.add_subparsers(dest="command", required=True)

    def execution(p: argparse.ArgumentParser) -> None:
        p.add_argument("--n-jobs", type=int, help="worker processes (overrides the campaign's [execution] n_jobs)")
        p.add_argument("--backend", choices=("loky", "dask"), help="worker pool (overrides [execution] backend)")
        p.add_argument("--scheduler", help="dask scheduler address, or 'local' to start a LocalCluster")
        p.add_argument("--resume", action="store_true", help="continue an interrupted run (or replay a finished one)")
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
    report = commands.add_parser("report", help="(re)build RUN_DIR/report from a saved run")
    report.add_argument("run_dirs", type=Path, nargs="+")
    cmp = commands.add_parser("compare", help="compare finished runs: fronts, radar and changes against the ACS")
    cmp.add_argument("run_dirs", type=Path, nargs="+")
    cmp.add_argument("--out", type=Path, required=True, help="output directory (report.pdf, PNGs, data/*.csv)")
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


def _run(args: argparse.Namespace, paths: list[Path], out: Path | None, per_campaign_out: bool) -> int:
    from .campaign import CampaignError, load_campaign
    from .engine import Run, execute
    from .parallel import Executor
    from .progress import Progress

    campaigns = [load_campaign(p) for p in paths]
    names = [c.name for c in campaigns]
    if len(set(names)) != len(names):
        raise CampaignError(f"{', '.join(map(str, paths))}: [campaign.name] must differ within a batch; got {names}")
    first = campaigns[0]
    n_jobs = args.n_jobs or max(c.n_jobs for c in campaigns)
    if n_jobs < 1:
        raise CampaignError(f"--n-jobs = {n_jobs} is not allowed; expected a positive integer")
    backend = args.backend or first.backend
    scheduler = args.scheduler or first.scheduler
    dirs = []
    for c in campaigns:
        if out is None:
            dirs.append(c.output)
        else:
            dirs.append(out / c.name if per_campaign_out else out)
    executor = Executor(n_jobs, backend, scheduler, first.chunks_per_worker)
    try:
        executor.__enter__()
    except (OSError, TimeoutError) as error:
        raise CampaignError(f"--scheduler {scheduler}: cannot reach the dask scheduler: {error}") from None
    try:
        caches: dict = {}
        runs = [Run(c, d, resume=args.resume, caches=caches) for c, d in zip(campaigns, dirs, strict=True)]
        progress = Progress(tty=False if args.no_progress else None)
        execute(runs, executor, progress, report=not args.no_report)
        for cache in caches.values():
            cache.close()
    finally:
        executor.__exit__(None, None, None)
    if per_campaign_out and len(dirs) > 1 and not args.no_report:
        _compare_batch(campaigns, dirs, out)
    return 0


def _compare_batch(campaigns, dirs: list[Path], out: Path | None) -> None:
    """After a batch: compare its optimisation runs into OUT/compare (or next to the runs)."""
    from .compare import CompareError, build_comparison

    runs = [d for c, d in zip(campaigns, dirs, strict=True) if c.kind == "nsga2"]
    if len(runs) < 2:
        return
    target = (out if out is not None else Path(os.path.commonpath([d.resolve() for d in runs]))) / "compare"
    try:
        paths = build_comparison(runs, target)
    except CompareError as error:  # e.g. a run without a feasible front: the runs themselves are done
        print(f"comparison not written: {error}", file=sys.stderr)
        return
    print(f"comparison of {len(runs)} runs: wrote {paths[-1]}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = _parser().parse_args(argv)
    if args.command in ("run", "batch", "validate"):
        from .campaign import CampaignError, load_campaign
        from .engine import RunError
        from .store import StoreError

        try:
            if args.command == "validate":
                for path in args.campaigns:
                    c = load_campaign(path)
                    print(
                        f"{path}: valid {c.kind} campaign {c.name!r}: {len(c.variables)} variables, "
                        f"{len(c.objectives)} objectives, {len(c.constraints)} constraints"
                    )
                return 0
            if args.command == "run":
                return _run(args, [args.campaign], args.out, per_campaign_out=False)
            return _run(args, list(args.campaigns), args.out, per_campaign_out=True)
        except (CampaignError, RunError, StoreError) as error:
            print(f"error: {error}", file=sys.stderr)
            return EXIT_BAD_INPUT
    if args.command == "report":
        from .report import build_report

        for directory in args.run_dirs:
            try:
                paths = build_report(directory)
            except FileNotFoundError as error:
                print(f"error: {error}", file=sys.stderr)
                return EXIT_BAD_INPUT
            print(f"{directory}: wrote {paths[-1]} and {len(paths) - 1} figures")
        return 0
    if args.command == "compare":
        from .compare import CompareError, build_comparison

        try:
            paths = build_comparison(args.run_dirs, args.out)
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
