"""The figures of every command (matplotlib; written to files, the backend left to the
caller)."""
