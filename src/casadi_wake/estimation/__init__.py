"""Parameter estimation from SCADA statistics (numpy beside the graph): the per-bin EnKF,
the MCMC posterior, the steering response of a yawed campaign and the filter over time. Names
are imported when first used."""

from .._util.lazy import lazy_exports

_EXPORTS = {**{n: ".enkf" for n in ("EnKFSettings", "EstimationError", "ParameterEstimate",
                                    "authors_settings", "estimate_parameters", "fit_sector",
                                    "scenario_masses")},
            **{n: ".posterior" for n in ("Posterior", "sample_posterior")},
            **{n: ".steering" for n in ("SteeringFit", "fit_steering", "steering_campaign",
                                        "steering_gains", "steering_skill", "planning_sd",
                                        "replay_blocks")},
            **{n: ".tracking" for n in ("ParameterFilter", "TrackingSettings")}}
__all__ = ["EnKFSettings", "EstimationError", "ParameterEstimate", "authors_settings",
           "estimate_parameters", "fit_sector", "scenario_masses", "Posterior",
           "sample_posterior", "SteeringFit", "fit_steering", "steering_campaign",
           "steering_gains", "steering_skill", "planning_sd", "replay_blocks", "ParameterFilter",
           "TrackingSettings"]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
