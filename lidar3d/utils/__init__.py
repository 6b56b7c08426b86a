"""Small utilities shared by tests, benchmarks and tools."""
from . import strict_json  # noqa: F401
from .saved_tensor_bytes import SavedTensorBytes  # noqa: F401
