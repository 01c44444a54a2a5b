"""What the long-wave imager sees: band radiance (8-12 um) of the airframe's parts at
temperatures from the flight condition, and of the sky, the ground and the clouds. Radiance
in W m^-2 sr^-1 over the band; temperatures in kelvin."""
import numpy as np

H_PLANCK = 6.62607015e-34
C_LIGHT = 2.99792458e8
K_BOLTZMANN = 1.380649e-23
BAND_M = (8e-6, 12e-6)

_T_TABLE_K = np.arange(100.0, 1500.0, 0.5)


def _band_radiance_exact(T_k):
    lam = np.linspace(BAND_M[0], BAND_M[1], 81)[:, None]
    T = np.atleast_1d(np.asarray(T_k, dtype=float))[None, :]
    b = 2 * H_PLANCK * C_LIGHT**2 / lam**5 / np.expm1(H_PLANCK * C_LIGHT / (lam * K_BOLTZMANN * T))
    return np.trapezoid(b, lam[:, 0], axis=0) if hasattr(np, "trapezoid") else np.trapz(
        b, lam[:, 0], axis=0)


_L_TABLE = _band_radiance_exact(_T_TABLE_K)


def band_radiance(T_k):
    """In-band radiance of a black body at T_k (tabulated Planck, 0.5 K steps)."""
    return np.interp(T_k, _T_TABLE_K, _L_TABLE)


def isa_temperature_k(altitude_m):
    """The International Standard Atmosphere's temperature in the troposphere."""
    return 288.15 - 0.0065 * min(altitude_m, 11000.0)


def recovery_temperature_k(ambient_k, speed_m_per_s, recovery_factor=0.89):
    """The skin's adiabatic wall temperature: ambient plus r V^2 / (2 cp) (turbulent boundary
    layer, r = 0.89)."""
    cp = 1005.0
    return ambient_k + recovery_factor * speed_m_per_s**2 / (2 * cp)


# Per-part temperatures relative to the skin's recovery temperature (mean, 1 sigma per run),
# kelvin: the wing skin over cold fuel a little cooler; the nacelles warmed by the core; the
# pylons by the bleed ducts; the inlets see the fan face at total temperature; the exhaust is
# the core nozzle and plug of a turbofan at cruise power (absolute, not relative).
PART_TEMPERATURE_K = {
    "fuselage": (0.0, 1.5),
    "wing": (-2.0, 1.5),
    "tail": (0.0, 1.5),
    "boom": (0.0, 1.5),
    "ruddevator": (0.0, 1.5),
    "nacelle": (12.0, 4.0),
    "pylon": (6.0, 3.0),
    "inlet": (2.0, 1.0),
}
EXHAUST_K = (620.0, 40.0)
EMISSIVITY = {"exhaust": 0.80, "inlet": 0.95}  # painted skin otherwise
SKIN_EMISSIVITY = 0.92
# Sun heating of a surface facing the sun: absorbed flux over the convective coefficient
# (grey paint absorptance 0.4, 1300 W m^-2 at altitude, h = 90 W m^-2 K^-1 at M 0.65).
SUN_HEATING_K = 0.4 * 1300.0 / 90.0


def draw_part_temperatures(parts, skin_k, rng):
    """One run's temperature (K) of each part."""
    out = []
    for p in parts:
        if p == "exhaust":
            out.append(EXHAUST_K[0] + EXHAUST_K[1] * rng.standard_normal())
        else:
            mean, sigma = PART_TEMPERATURE_K.get(p, (0.0, 1.5))
            out.append(skin_k + mean + sigma * rng.standard_normal())
    return np.array(out)


def emissivity_of(parts):
    return np.array([EMISSIVITY.get(p, SKIN_EMISSIVITY) for p in parts])


class ValueNoise:
    """Smooth random fields on a plane: fractal value noise on a hashed lattice."""

    def __init__(self, rng, octaves=4):
        self.perm = rng.permutation(1024)
        self.values = rng.random(1024)
        self.octaves = octaves

    def _lattice(self, i, j):
        return self.values[self.perm[(self.perm[i & 1023] + j) & 1023]]

    def _octave(self, x, y):
        i, j = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
        fx, fy = x - i, y - j
        sx, sy = fx * fx * (3 - 2 * fx), fy * fy * (3 - 2 * fy)
        a = self._lattice(i, j) * (1 - sx) + self._lattice(i + 1, j) * sx
        b = self._lattice(i, j + 1) * (1 - sx) + self._lattice(i + 1, j + 1) * sx
        return a * (1 - sy) + b * sy

    def __call__(self, x, y):
        total, weight, amplitude, f = 0.0, 0.0, 1.0, 1.0
        for _ in range(self.octaves):
            total = total + amplitude * self._octave(x * f, y * f)
            weight += amplitude
            amplitude *= 0.5
            f *= 2.03
        return total / weight


class Sky:
    """The long-wave sky from an aircraft at altitude: an atmosphere above that grows
    brighter towards the horizon (its path lengthens), the ground below seen through the
    lower atmosphere, a broken cloud deck below and thin cirrus above. The clouds are fixed to
    the air mass and drift with the wind, so they move through the image as the aircraft
    flies."""

    def __init__(self, altitude_m, rng):
        self.altitude_m = altitude_m
        t_amb = isa_temperature_k(altitude_m)
        self.L_air = band_radiance(t_amb - 10.0)      # the emitting layer above, colder
        self.tau_up = 0.12                            # zenith optical depth above 7.6 km
        self.L_low = band_radiance(265.0)             # the lower atmosphere's path radiance
        self.L_ground = band_radiance(285.0 + 5.0 * rng.standard_normal())
        self.tau_down = 0.8
        self.deck_m = rng.uniform(2000.0, 5000.0)     # cloud deck height
        self.L_deck = band_radiance(isa_temperature_k(self.deck_m))
        self.cover = rng.uniform(0.25, 0.5)
        self.cirrus_m = altitude_m + rng.uniform(1500.0, 3000.0)
        self.L_cirrus = band_radiance(isa_temperature_k(min(self.cirrus_m, 11000.0)))
        self.cirrus_emissivity = rng.uniform(0.1, 0.4)
        self.noise_deck = ValueNoise(rng)
        self.noise_cirrus = ValueNoise(rng)
        self.wind_m_per_s = rng.normal(0.0, 15.0, 2)

    def radiance(self, d_n, p_n_m, t_s, clouds=True):
        """Radiance along unit NED directions d_n (..., 3) seen from p_n_m (NED metres from a
        fixed point at this altitude) at time t_s; clouds=False: the clear sky and ground."""
        sin_el = -d_n[..., 2]
        up = np.maximum(sin_el, 0.02)
        sky = self.L_air * (1 - np.exp(-self.tau_up / up))
        down = np.maximum(-sin_el, 0.02)
        a = np.exp(-self.tau_down / down)
        ground = self.L_ground * a + self.L_low * (1 - a)
        w = np.clip(0.5 + sin_el / 0.01, 0, 1)  # the horizon blurred by haze over ~0.5 deg
        if not clouds:
            return sky * w + ground * (1 - w)
        # the cloud deck below: where the ray meets it, a cloud where the field passes cover
        drift = self.wind_m_per_s * t_s
        s = (self.altitude_m - self.deck_m) / down
        x = (p_n_m[0] + d_n[..., 0] * s - drift[0]) / 3000.0
        y = (p_n_m[1] + d_n[..., 1] * s - drift[1]) / 3000.0
        c = np.clip((self.noise_deck(x + 500.0, y + 500.0) - (1 - self.cover)) / 0.08, 0, 1)
        ground = ground * (1 - c) + (self.L_deck * a + self.L_low * (1 - a)) * c
        s = (self.cirrus_m - self.altitude_m) / up
        x = (p_n_m[0] + d_n[..., 0] * s - 1.5 * drift[0]) / 5000.0
        y = (p_n_m[1] + d_n[..., 1] * s - 1.5 * drift[1]) / 5000.0
        e = self.cirrus_emissivity * np.clip(self.noise_cirrus(x + 900.0, y + 900.0) * 2 - 0.8,
                                             0, 1)
        sky = sky * (1 - e) + self.L_cirrus * e
        return sky * w + ground * (1 - w)
