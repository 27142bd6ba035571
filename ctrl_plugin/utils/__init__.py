"""Small shared helpers (file I/O); nothing here registers a module."""
from .io import atomic_directory, atomic_write

__all__ = ['atomic_directory', 'atomic_write']
