"""Stability proxies the SCADA carries (no turbulence channel): the sun's elevation."""

from __future__ import annotations

import numpy as np
import pandas as pd


def solar_elevation_deg(time_utc, latitude_deg: float, longitude_deg: float) -> np.ndarray:
    """Approximate solar elevation (deg, +-0.5 deg: Cooper's declination, no equation of time)
    at UTC times ``time_utc`` (array-like of timestamps, shape (T,)) for a site at
    ``latitude_deg`` north, ``longitude_deg`` east."""
    if not (-90.0 <= latitude_deg <= 90.0 and -180.0 <= longitude_deg <= 360.0):
        raise ValueError(f"latitude/longitude out of range: {latitude_deg!r}, {longitude_deg!r}")
    t = pd.DatetimeIndex(pd.to_datetime(time_utc, utc=True))
    doy = t.day_of_year.to_numpy(float)
    hours = t.hour.to_numpy(float) + t.minute.to_numpy(float) / 60.0
    decl = np.radians(23.44) * np.sin(2.0 * np.pi * (284.0 + doy) / 365.0)
    hour_angle = np.radians(15.0 * (hours + longitude_deg / 15.0 - 12.0))
    lat = np.radians(latitude_deg)
    return np.degrees(np.arcsin(np.sin(lat) * np.sin(decl)
                                + np.cos(lat) * np.cos(decl) * np.cos(hour_angle)))
