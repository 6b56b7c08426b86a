"""ConfigError: a config file or override is wrong; the message names the file, line and/or key."""


class ConfigError(Exception):
    """A config file or override is wrong; the message names the file and/or key."""
