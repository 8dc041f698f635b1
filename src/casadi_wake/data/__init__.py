"""SCADA in, bins out: reading a long or wide table (``read_scada``, time stamps to UTC,
power checked in kW), quality control (``quality_filter``, every removed row with its
reason), northing calibration (``calibrate_northing``), static misalignment, bins with
their conditions (``bin_scada``), empirical power curves and synthetic SCADA from any
plant. Ships La Haute Borne's 2014 record (``shipped_path``; its README credits ENGIE)."""

from .._util.lazy import lazy_exports

_EXPORTS = {"read_scada": ".scada", "read_layout": ".scada", "quality_filter": ".scada", "shipped_path": ".scada",
            "set_naive_timezone": ".scada", "set_time_format": ".scada", "prepare_scada": ".prepare", "calibrate_northing": ".northing",
            "apply_northing": ".northing",
            "static_misalignment": ".misalignment", "BinSpec": ".binning",
            "bin_scada": ".binning", "method_of_bins": ".power_curve",
            "empirical_turbine": ".power_curve",
            "synthetic_scada": ".synthetic", "solar_elevation_deg": ".stability"}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
