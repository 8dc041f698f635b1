"""Parameter estimation from SCADA statistics (numpy beside the graph)."""

from .enkf import (EnKFSettings, EstimationError, ParameterEstimate, authors_settings,
                   estimate_parameters, fit_sector, scenario_masses)

__all__ = ["EnKFSettings", "EstimationError", "ParameterEstimate", "authors_settings",
           "estimate_parameters", "fit_sector", "scenario_masses"]
