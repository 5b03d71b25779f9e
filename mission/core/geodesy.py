"""WGS84 <-> local ENU about a scenario origin, via pymap3d (no hand-written geodesy).

Altitudes: ``alt_amsl_m`` is the origin's altitude (treated as the ellipsoidal height pymap3d
expects;
smoothcover uses the same convention both ways, so round trips are exact to numerical precision).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class GeoOrigin:
    """Geographic origin of the local ENU frame."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float

    def to_enu(self, lat_deg: ArrayLike, lon_deg: ArrayLike, alt_amsl_m: ArrayLike | None = None
               ) -> NDArray[np.float64]:
        """WGS84 points to local ENU metres, shape (..., 3).

        ``alt_amsl_m`` defaults to the origin's.
        """
        lat = np.asarray(lat_deg, dtype=float)
        lon = np.asarray(lon_deg, dtype=float)
        alt = np.full_like(lat, self.alt_amsl_m) if alt_amsl_m is None else np.asarray(
            alt_amsl_m, dtype=float)
        e, n, u = pymap3d.geodetic2enu(lat, lon, alt, self.lat_deg, self.lon_deg, self.alt_amsl_m)
        return np.stack([np.asarray(e), np.asarray(n), np.asarray(u)], axis=-1)

    def to_geodetic(self, pos_enu_m: ArrayLike) -> NDArray[np.float64]:
        """Local ENU metres (..., 3) (or (..., 2), then on the origin's altitude) to
        (..., 3) columns lat_deg, lon_deg, alt_amsl_m."""
        p = np.asarray(pos_enu_m, dtype=float)
        up = p[..., 2] if p.shape[-1] == 3 else np.zeros(p.shape[:-1])
        lat, lon, alt = pymap3d.enu2geodetic(p[..., 0], p[..., 1], up,
                                             self.lat_deg, self.lon_deg, self.alt_amsl_m)
        return np.stack([np.asarray(lat), np.asarray(lon), np.asarray(alt)], axis=-1)
