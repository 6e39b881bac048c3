"""Helpers of the config section tests."""

import pytest

from cfplan.config import load_config
from cfplan.errors import ConfigError


def refused(override: str, key: str) -> None:
    """load_config with one override raises ConfigError naming the dotted key."""
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(None, [override])
