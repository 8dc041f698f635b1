"""The run plumbing's one error: an output folder that cannot be used."""


class OutputError(ValueError):
    """The output folder cannot be used (one line naming it and saying what to do)."""
