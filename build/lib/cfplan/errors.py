"""The one exception type a user is meant to see: the CLI prints it as one line, exit 2."""


class CfplanError(Exception):
    """Bad input or an unusable file: a message a person can act on, never a traceback."""


class ConfigError(CfplanError):
    """A config file or override that does not match the typed config."""


class StoreError(CfplanError):
    """An HDF5 file that is missing, of another kind or of another schema version."""
