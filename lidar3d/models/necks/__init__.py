"""models/necks."""
from . import second_fpn  # noqa: F401
