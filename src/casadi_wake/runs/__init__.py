"""The run plumbing every command shares: output folders it owns (``outputs``: manifests,
the journalled commit, paths read from files checked), a lock per folder, run metadata, the
solver cache, clean interrupts, progress bars and messages, the Dask client and TLS."""

from .._util.lazy import lazy_exports

_EXPORTS = {"OutputSet": ".outputs", "OutputError": ".errors", "folder_state": ".outputs",
            "write_metadata": ".metadata", "run_metadata": ".metadata"}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
