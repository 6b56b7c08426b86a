"""Small utilities shared by tests, benchmarks and tools."""
from .saved_tensor_bytes import SavedTensorBytes  # noqa: F401
