"""Run a campaign from Python, shortened, and read its results: the API a notebook uses.

``python examples/api_run.py [CAMPAIGN] [OUT]`` (default: campaigns/quick.toml, two generations, into a temporary
directory). Prints the front's size, its first designs and the hypervolume of each generation.
"""

import dataclasses
import sys
import tempfile
from pathlib import Path

import study

ROOT = Path(__file__).resolve().parents[1]


def main(campaign_path: Path, out: Path) -> study.RunResults:
    campaign = study.load_campaign(campaign_path)  # a study.campaign.CampaignError names the file and key
    short = dataclasses.replace(campaign, generations=2)  # campaigns are frozen: change a copy
    results = study.run(short, out=out, n_jobs="auto", cache=False, report=False, progress=None)
    print(f"{short.name}: {len(results.pareto)} designs on the front after {len(results.history)} generations")
    print(results.pareto.iloc[:3, :5].to_string(index=False))
    print("hypervolume by generation:", results.history.hypervolume.round(4).tolist())
    again = study.load_run(out)  # the same run, read back from its directory (pareto.csv, history.csv, ...)
    assert len(again.pareto) == len(results.pareto) and again.manifest["status"] == "finished"
    return results


if __name__ == "__main__":
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "campaigns" / "quick.toml"
    if len(sys.argv) > 2:
        main(path, Path(sys.argv[2]))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(path, Path(tmp) / "run")
