"""Ship a trained checkpoint as the model `plan --depth` and `DepthPlanner` use by default:
copy it to models/cfplan_mixed.pt, export it to cfplan/assets/cfplan_mixed.npz (the portable model
that plans without torch: `cfplan export-model`) and write models/CARD.md (data, config,
code version, validation metrics, test figures and the commands that made them).

    python scripts/tools/ship_model.py --model runs/targets/robust.pt --eval runs/targets/eval
        [--data data/mixed] [--made-by "python scripts/studies/compare_targets.py"]

--eval: an evaluate output folder of the held-out test scenes (its report.md is quoted).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from cfplan.config import config_to_yaml
from cfplan.learn.checkpoint import read_checkpoint
from cfplan.learn.report import format_metrics
from cfplan.stages.export_model import run as export_model
from cfplan.storage.atomic import atomic_write, atomic_write_text
from cfplan.storage.version import stored_config

SHIPPED = Path("models/cfplan_mixed.pt")
PORTABLE = SHIPPED.with_suffix(".npz")  # stages.plan_depth.SHIPPED_MODEL


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", type=Path, required=True)
    parser.add_argument("--eval", type=Path, default=None)
    parser.add_argument("--data", type=Path, default=Path("data/mixed"))
    parser.add_argument("--made-by", default="python scripts/studies/compare_targets.py")
    args = parser.parse_args()
    state = read_checkpoint(args.model)
    cfg = stored_config(state["config"], args.model)
    if args.eval is not None:
        report = demoted((args.eval / "report.md").read_text()).strip()
        tested = [f"From `{args.eval}/report.md`:", "", report]
    else:
        tested = ["Not evaluated on the test scenes yet."]
    used = [*state.get("train_rows", []), *state.get("val_rows", [])]
    choice = cfg.train.target == "choice"
    kept = (
        "scenes with the bank's outcomes, "
        if choice
        else f"labels kept (`train.successful_only: {cfg.train.successful_only}`), "
    )
    SHIPPED.parent.mkdir(exist_ok=True)
    atomic_write(SHIPPED, lambda tmp: shutil.copyfile(args.model, tmp))
    gap = export_model(SHIPPED, PORTABLE)
    lines = [
        "# The shipped gain predictor",
        "",
        f"`{PORTABLE}` is what `cfplan plan --depth` and `cfplan.DepthPlanner.load()` plan "
        "with when given neither `--model` nor `--gains` (`--gains default` plans with the "
        f"config's default gains instead). It is the portable export of `{SHIPPED}`, the "
        "torch checkpoint that training wrote and evaluate measured (`cfplan export-model "
        f"--model {SHIPPED} --out {PORTABLE}`: numpy and numba, no torch; the largest "
        f"difference of their log-gains on the export's check clouds is {gap:.1e}).",
        "",
        "## How it was made",
        "",
        f"- data: `{args.data}` (see its CARD.md), the labelled mixed-family training scenes "
        f"up to index {max(used, default=-1)}: {len(used)} {kept}"
        f"{len(state.get('train_rows', []))} trained on and {len(state.get('val_rows', []))} "
        "held out for validation",
        f"- target: `train.target: {cfg.train.target}`; best epoch {state['epoch'] + 1}",
        f"- bank (the candidates after the prediction): {bank_kind(state)}",
        f"- code version {state['code_version']}",
        f"- command: `{args.made_by}`, then "
        f"`python scripts/tools/ship_model.py --model {args.model}"
        + (f" --eval {args.eval}`" if args.eval else "`"),
        "",
        "## Validation" + (" (choosing among the bank)" if choice else " (normalised log-gains)"),
        "",
        "```",
        format_metrics(state.get("metrics", {})),
        "```",
        "",
        "## Held-out test scenes (true geometry)",
        "",
        *tested,
        "",
        "## Config",
        "",
        "```yaml",
        config_to_yaml(cfg).rstrip(),
        "```",
        "",
    ]
    atomic_write_text(SHIPPED.parent / "CARD.md", "\n".join(lines))
    print(f"wrote {SHIPPED}, {PORTABLE} and {SHIPPED.parent / 'CARD.md'}")


def bank_kind(state: dict) -> str:
    bank = state.get("bank", [])
    if "bank_kind" in state:
        return state["bank_kind"]
    if stored_config(state["config"], "the model").train.target == "choice":
        return (
            f"the {len(bank)} vectors whose outcomes it learned (a label-bank file): the "
            "network chooses among them; bank + verify tries them in their stored order"
        )
    return f"{len(bank)} typical training labels (learn.targets.gain_bank)"


def demoted(markdown: str) -> str:
    """The report's headings two levels down, under this card's."""
    return "\n".join("##" + ln if ln.startswith("#") else ln for ln in markdown.splitlines())


if __name__ == "__main__":
    sys.exit(main())
