"""One typed config, loaded from YAML and overridden from the command line.

Every section is a frozen dataclass (a module per group of sections here); a key that is
not a field is rejected with its dotted name, so a typo never silently becomes a new
setting. Choices are `Literal` types; every section checks its own ranges (`problems()`)
when it is built, so a bad value is refused once, at load, with the key named. The
resolved config is stored (as YAML) inside every output file.
"""

from cfplan.config.learning import LabelConfig, NetworkConfig, TrainConfig
from cfplan.config.loading import (
    LABEL_SECTIONS,
    LATER_KEYS,
    SCENE_SECTIONS,
    Config,
    config_from_yaml,
    config_to_yaml,
    load_config,
    replace_section,
    sections_yaml,
)
from cfplan.config.planning import (
    CostConfig,
    GainsConfig,
    PlannerConfig,
    RolloutConfig,
    VerifyConfig,
)
from cfplan.config.scenes import (
    FAMILIES,
    BinConfig,
    BoardsConfig,
    BoxRegion,
    CageConfig,
    CrateConfig,
    CubbyConfig,
    MixedConfig,
    ScenesConfig,
    ShelfConfig,
    TableConfig,
)
from cfplan.config.sensing import CameraConfig, PerceptionConfig, RobotConfig

__all__ = [
    "FAMILIES",
    "LABEL_SECTIONS",
    "LATER_KEYS",
    "SCENE_SECTIONS",
    "BinConfig",
    "BoxRegion",
    "CageConfig",
    "CameraConfig",
    "Config",
    "CrateConfig",
    "CostConfig",
    "CubbyConfig",
    "GainsConfig",
    "LabelConfig",
    "MixedConfig",
    "NetworkConfig",
    "PerceptionConfig",
    "PlannerConfig",
    "RobotConfig",
    "RolloutConfig",
    "ScenesConfig",
    "ShelfConfig",
    "TableConfig",
    "BoardsConfig",
    "TrainConfig",
    "VerifyConfig",
    "config_from_yaml",
    "config_to_yaml",
    "load_config",
    "replace_section",
    "sections_yaml",
]
