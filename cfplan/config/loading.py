"""The whole config: built from defaults, a YAML file and overrides, written back as YAML."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from cfplan.config.checks import (
    MAX_INT,
)
from cfplan.config.learning import LabelConfig, TrainConfig
from cfplan.config.planning import CostConfig, PlannerConfig, RolloutConfig, VerifyConfig
from cfplan.config.scenes import ScenesConfig
from cfplan.config.sensing import CameraConfig, PerceptionConfig, RobotConfig
from cfplan.errors import ConfigError


@dataclass(frozen=True)
class Config:
    """The whole pipeline's settings, one section per stage."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    scenes: ScenesConfig = field(default_factory=ScenesConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    rollout: RolloutConfig = field(default_factory=RolloutConfig)
    cost: CostConfig = field(default_factory=CostConfig)
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    label: LabelConfig = field(default_factory=LabelConfig)
    train: TrainConfig = field(default_factory=TrainConfig)


# --------------------------------------------------------------------------- loading


def load_config(path: str | Path | None = None, overrides: typing.Sequence[str] = ()) -> Config:
    """Build the config from defaults, an optional YAML file and `section.key=value` overrides."""
    raw: dict[str, Any] = {}
    if path is not None:
        raw = _read_yaml(Path(path))
    for item in overrides:
        _apply_override(raw, item)
    _retire(raw, stored=False)
    return _build(Config, raw, prefix="", base=Config())


def config_from_yaml(text: str) -> Config:
    """Rebuild a config from the YAML stored inside an output file."""
    try:
        data = yaml.safe_load(text) or {}
    except (yaml.YAMLError, TypeError, ValueError):
        raise ConfigError("stored config is not valid YAML") from None
    if not isinstance(data, dict):
        raise ConfigError("stored config is not a mapping")
    _retire(data, stored=True)
    return _build(Config, data, prefix="", base=Config())


# Keys this version no longer reads -> what took their place. A file made before stays
# readable (what it holds did not depend on them); a config the user gives is told the new key.
RETIRED_KEYS = {
    "verify.guide_time": "verify.guide_iterations (RRT-Connect's budget in iterations, not s)",
}


def _retire(raw: dict[str, Any], stored: bool) -> None:
    """Drop RETIRED_KEYS from a stored config; name their successor where the user gave one."""
    for dotted, successor in RETIRED_KEYS.items():
        section, key = dotted.split(".")
        values = raw.get(section)
        if not isinstance(values, dict) or key not in values:
            continue
        if not stored:
            raise ConfigError(f"config key '{dotted}' was retired: use {successor}")
        del values[key]


def config_to_yaml(cfg: Config) -> str:
    """The resolved config as YAML (tuples written as lists), stable key order."""
    return yaml.safe_dump(_to_plain(cfg), sort_keys=False)


# The sections that decide what a file holds: a resumed file (or a labels file's scenes) is
# checked against these alone, so an unrelated setting (say train.epochs) changed between two
# sessions does not strand a half-labelled dataset.
SCENE_SECTIONS = ("robot", "scenes", "camera", "perception")
LABEL_SECTIONS = ("robot", "planner", "rollout", "cost", "label")


# Keys added after datasets were made with these sections: left out of sections_yaml while
# they hold their defaults, so that files made before them (data/mixed) keep matching the
# scenes regenerated now. Each is one that does not change what gen-scenes, label or
# label-bank produce at its default.
LATER_KEYS = (
    "scenes.motion",
    "scenes.mover_speed",
    "scenes.block_time",
    "robot.limit_scale",
    "perception.min_valid_share",
    "perception.visibility_pitch",
    "perception.ray_stride",
    "perception.no_return",
    "perception.mover_again",
    "perception.mover_unseen",
    "camera.shoulder_share",
    "camera.shoulder_azimuth_deg",
    "camera.shoulder_distance",
    "camera.shoulder_height",
)


def sections_yaml(cfg: Config, sections: typing.Sequence[str]) -> str:
    """Some sections of the resolved config as YAML, in the given order (LATER_KEYS at
    their defaults left out)."""
    plain = _to_plain(cfg)
    defaults = _to_plain(Config())
    chosen = {name: dict(plain[name]) for name in sections}
    for dotted in LATER_KEYS:
        section, key = dotted.split(".")
        if section in chosen and chosen[section][key] == defaults[section][key]:
            del chosen[section][key]
    return yaml.safe_dump(chosen, sort_keys=False)


def replace_section(cfg: Config, section: str, **changes: Any) -> Config:
    """A copy of `cfg` with some fields of one section changed, checked like a loaded one."""
    sub = getattr(cfg, section)
    changed = _build(type(sub), changes, prefix=f"{section}.", base=sub)
    return dataclasses.replace(cfg, **{section: changed})


def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise ConfigError(f"config file {path} is not text (a binary file?)") from None
    except OSError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping of sections")
    return data


def _apply_override(raw: dict[str, Any], item: str) -> None:
    key, sep, value = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"override '{item}' must look like section.key=value")
    parts = key.strip().split(".")
    node = raw
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"override '{item}': '{part}' is not a section")
        node = child
    try:
        node[parts[-1]] = yaml.safe_load(value)
    except yaml.YAMLError:
        raise ConfigError(f"override '{item}': value is not valid YAML") from None


def _build(cls: type, data: Any, prefix: str, base: Any) -> Any:
    """`base` with the fields named in `data` replaced (checked and coerced)."""
    where = prefix.rstrip(".") or "config"
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"unknown config key '{prefix}{unknown[0]}'")
    kwargs = {
        name: _coerce(hints[name], data[name], f"{prefix}{name}", getattr(base, name))
        for name in data
    }
    built = dataclasses.replace(base, **kwargs)
    check = getattr(built, "problems", None)
    for key, message in check() if check else []:
        value = getattr(built, key)
        shown = list(value) if isinstance(value, tuple) else value
        raise ConfigError(f"config key '{prefix}{key}' {message} (got {shown!r})")
    return built


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _coerce(tp: Any, value: Any, key: str, default: Any = None) -> Any:
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):  # a section object given in code (replace_section)
            value = _to_plain(value)
        return _build(tp, value, prefix=f"{key}.", base=default)
    origin = typing.get_origin(tp)
    if origin is tuple:
        args = typing.get_args(tp)
        homogeneous = len(args) == 2 and args[1] is Ellipsis
        if homogeneous and _is_number(value) and isinstance(default, tuple) and default:
            # One number for a list of numbers fills every entry (e.g. all 7 agents' k_cf).
            value = [value] * len(default)
        if not isinstance(value, list | tuple):
            raise ConfigError(f"config key '{key}' must be a list, got {value!r}")
        if homogeneous:
            return tuple(_coerce(args[0], v, key) for v in value)
        if len(value) != len(args):
            raise ConfigError(f"config key '{key}' must have {len(args)} entries, got {len(value)}")
        return tuple(_coerce(a, v, key) for a, v in zip(args, value, strict=True))
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            known = ", ".join(str(c) for c in choices)
            raise ConfigError(f"config key '{key}' must be one of {known}, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(args[0], value, key)
    if tp is float:
        value = _yaml11_float(value)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"config key '{key}' must be a number, got {value!r}")
        if not math.isfinite(value):  # NaN passes every comparison check, inf most of them
            raise ConfigError(f"config key '{key}' must be a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"config key '{key}' must be an integer, got {value!r}")
        if not -MAX_INT <= value <= MAX_INT:
            raise ConfigError(f"config key '{key}' must fit in 64 bits, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"config key '{key}' must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"config key '{key}' must be a string, got {value!r}")
        return value
    return value


def _yaml11_float(value: Any) -> Any:
    """PyYAML reads '1e-9' (no dot) as a string; as a float setting it is the number."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def _to_plain(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        return {f.name: _to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [_to_plain(v) for v in obj]
    return obj
