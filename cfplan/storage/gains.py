"""Reading a gain vector from the command line's --gains: 'default', YAML or a labels file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from cfplan.config import PlannerConfig
from cfplan.errors import CfplanError
from cfplan.planner import gains as G  # noqa: N812
from cfplan.planner.gains import default_gains
from cfplan.storage.atomic import atomic_write_text


def load_gains(
    spec: str,
    cfg: PlannerConfig,
    index: int | None = None,
    scenes_fingerprint: str | None = None,
) -> np.ndarray:
    """The 36 gains named by `spec`: 'default' (the config's), a YAML file holding either
    `gains: [36 numbers]` or one value (or 7) per group plus r_d, or a labels file (the
    label of scene `index`, refused unless it was made from the scenes whose fingerprint
    is scenes_fingerprint, when that is given)."""
    if spec == "default":
        return default_gains(cfg)
    path = Path(spec)
    if not path.exists():
        raise CfplanError(f"gains file not found: {path}")
    if path.suffix in (".h5", ".hdf5"):
        # imported here: plan --depth loads this module, and only a labels file needs h5py
        from cfplan.storage.records import LABELS_KIND, LABELS_SCHEMA, RecordReader

        with RecordReader(path, LABELS_KIND, LABELS_SCHEMA) as reader:
            if index is None:
                raise CfplanError("a labels file needs a scene index to pick the gains")
            made_from = str(reader.attrs.get("scenes_fingerprint", ""))
            if scenes_fingerprint is not None and made_from != scenes_fingerprint:
                raise CfplanError(f"--gains {path} holds the labels of other scenes")
            raw = reader.group(index)["gains"][()]
        return _checked(raw, path)
    try:
        data = yaml.safe_load(path.read_text())
    except UnicodeDecodeError:
        raise CfplanError(f"gains file {path} is not text (a binary file?)") from None
    except (OSError, yaml.YAMLError) as exc:
        raise CfplanError(f"cannot read gains file {path}: {exc}") from None
    return _checked(_from_yaml(data, path), path)


def load_gains_meta(path: Path) -> dict:
    """The 'meta' mapping of a gains YAML (its provenance); {} where it holds none."""
    try:
        data = yaml.safe_load(path.read_text())
    except (UnicodeDecodeError, OSError, yaml.YAMLError):
        raise CfplanError(f"cannot read gains file {path}") from None
    meta = data.get("meta") if isinstance(data, dict) else None
    return meta if isinstance(meta, dict) else {}


def save_gains_yaml(
    path: str | Path, p: np.ndarray, note: str = "", meta: dict | None = None
) -> None:
    """Write a gain vector as YAML in the per-group form load_gains reads (full precision,
    so a saved vector reproduces its rollouts exactly)."""
    p = G.validate(p)
    data: dict = {name: [float(v) for v in p[G.group_slice(name)]] for name in G.GROUPS}
    data["r_d"] = float(p[G.R_D])
    if meta:
        data["meta"] = meta
    text = (f"# {note}\n" if note else "") + yaml.safe_dump(data, sort_keys=False)
    atomic_write_text(path, text)


def _from_yaml(data, path: Path) -> np.ndarray:
    if isinstance(data, dict) and "gains" in data:
        return np.asarray(data["gains"], dtype=object)
    if isinstance(data, dict):
        data = {k: v for k, v in data.items() if k != "meta"}  # provenance, not gains
        missing = [k for k in (*G.GROUPS, "r_d") if k not in data]
        unknown = sorted(set(data) - {*G.GROUPS, "r_d"})
        if unknown:
            raise CfplanError(f"gains file {path}: unknown key '{unknown[0]}'")
        if missing:
            raise CfplanError(f"gains file {path}: missing key '{missing[0]}'")
        try:
            return G.from_groups({k: data[k] for k in G.GROUPS}, float(data["r_d"]))
        except (TypeError, ValueError) as exc:
            raise CfplanError(f"gains file {path}: {exc}") from None
    raise CfplanError(f"gains file {path} must hold 'gains: [36 numbers]' or one entry per group")


def _checked(raw, path: Path) -> np.ndarray:
    try:
        values = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise CfplanError(f"gains file {path}: gains must be numbers") from None
    try:
        return G.validate(values)
    except ValueError as exc:
        raise CfplanError(f"gains file {path}: {exc}") from None
