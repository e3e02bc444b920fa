"""scanray host tool: scene loading and validation, blob compiler, CLI."""

__version__ = "0.1.0"
