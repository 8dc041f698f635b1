"""Parameter estimation from SCADA statistics (numpy beside the graph)."""

from .enkf import (EnKFSettings, EstimationError, ParameterEstimate, authors_settings,
                   estimate_parameters, fit_sector, scenario_masses)
from .posterior import Posterior, sample_posterior
from .steering import (SteeringFit, fit_steering, planning_sd, replay_blocks,
                       steering_campaign, steering_gains, steering_skill)
from .tracking import ParameterFilter, TrackingSettings

__all__ = ["EnKFSettings", "EstimationError", "ParameterEstimate", "authors_settings",
           "estimate_parameters", "fit_sector", "scenario_masses", "Posterior",
           "sample_posterior", "SteeringFit", "fit_steering", "steering_campaign",
           "steering_gains", "steering_skill", "planning_sd", "replay_blocks", "ParameterFilter",
           "TrackingSettings"]
