"""Helpers with no package imports: angles, argument checks, Markdown tables, statistics,
bounded YAML, the version and the layer list (``layers.LAYERS``)."""
