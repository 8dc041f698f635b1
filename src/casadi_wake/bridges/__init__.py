"""All FLORIS I/O (the ``floris`` extra): a FLORIS model from a YAML, the farm and turbines of
one, set-point tables to and from FLORIS's and hycon's ``df_opt``, and tables evaluated inside
FLORIS with FLORIS's own AEP."""

from .._util.lazy import lazy_exports

_EXPORTS = {name: ".floris" for name in (
    "floris_model", "floris_input_dict", "turbines_from_floris", "farm_from_floris",
    "floris_model_for", "table_to_floris", "check_df_opt", "df_opt_for_csv",
    "write_floris_table", "table_from_floris", "floris_conditions", "free_stream_floris",
    "evaluate_in_floris")}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
