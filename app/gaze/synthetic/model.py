"""Per-participant parameters of the synthetic eye–head model, the ranges they are drawn from, and
the movement laws (main sequences, movement profiles) that every part of the simulator shares.

The laws follow the eye–head coordination literature:
- saccade duration D = slope·A + intercept (~2.2 ms/deg + 21 ms; Carpenter 1988, Baloh 1975) with a
  minimum-jerk profile, so peak velocity 1.875·A/D rises with amplitude and saturates near
  1.875/slope (the main sequence, Bahill et al. 1975);
- head movements are slower, critically damped shifts with D_h = d0 + d1·A_h (Freedman & Sparks
  1997), made only when the eye would otherwise end too far off-centre (a per-participant dead
  zone, Stahl 1999), with a head share rising with eccentricity: A_h = g·(|E| − r) for an offset E
  beyond it; participants range from eye-movers to head-movers (Fuller 1992);
- smooth pursuit with gain < 1 and catch-up saccades once the position error passes a threshold
  (de Brouwer et al. 2002).
Ranges were tuned so that `calibration.gaze_statistics` of synthetic trials falls inside the
per-participant spread of the real recordings (docs/synthetic.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

_DEG = math.pi / 180.0
_MS = 1e-3


@dataclass(frozen=True)
class ParticipantParams:
    """One simulated participant. Angles in radians, times in seconds, lengths in metres."""

    # Geometry (spec D.1): eye positions in the head frame and the head's place in the world.
    ipd: float
    eye_depth: float  # eyes sit this far behind the head origin (negative z in the head frame)
    head_height: float  # head origin (0, head_height, 0), world
    # Perception and reaction.
    perception_delay: float  # the scene is seen this late, extrapolated at its last seen velocity
    latency_min: float  # saccade latency ~ U[latency_min, latency_max], drawn per saccade
    latency_max: float
    # Saccades.
    saccade_slope: float  # s per rad of amplitude (main sequence)
    saccade_intercept: float  # s
    undershoot: float  # saccades land at this fraction of the error (then a corrective saccade)
    landing_scatter: float  # s.d. of the landing error, as a fraction of amplitude
    # Smooth pursuit.
    pursuit_gain: float
    catch_up_threshold: float  # position error that triggers a catch-up (or corrective) saccade
    # Eye-in-head range (oculomotor limits) and the eye's preferred position in the head.
    eye_range_yaw: float
    eye_range_up: float
    eye_range_down: float
    eye_rest_pitch: float
    eye_rest_yaw: float
    # Head.
    head_threshold: float  # eye offset (beyond the rest position) below which the head stays still
    head_residual: float  # r in A_h = g·(|E| − r): the offset the head leaves to the eye
    head_gain_yaw: float  # g per axis: people turn more than they nod
    head_gain_pitch: float
    head_pursuit_gain: float  # the head also follows a pursued target's motion at this fraction
    head_lag: float  # head onset after the eye's
    head_duration_base: float  # d0 (s)
    head_duration_slope: float  # d1 (s per rad)
    head_wander: float  # s.d. of the head's slow postural sway (rad)
    head_wander_tau: float  # its correlation time (s)
    # Fixation noise: slow drift shared by both eyes, tracker noise per eye, and the tracker's
    # calibration error per eye, (left pitch, left yaw, right pitch, right yaw).
    drift: float
    drift_tau: float
    tracker_noise: float
    eye_bias: tuple[float, float, float, float]
    # Visual search.
    search_scale: float  # nearer cubes are preferred: weight exp(−angle / search_scale)
    explore_probability: float  # chance of a look elsewhere before the next cube
    explore_fixation: float  # how long such a look lasts (s, mean)
    give_up: float  # a cube looked at this long without vanishing is abandoned (s)
    # Blinks and tracker dropouts (spec B.5), per eye, written as exact zero vectors.
    blink_rate: float  # per second
    blink_rows_min: int  # blink length in 120 Hz rows ~ U[min, max]
    blink_rows_max: int
    long_blink_probability: float  # some closures last longer (tracker losses, 25-60 rows)
    blink_both_probability: float  # otherwise only one eye closes
    blink_eye_jitter: int  # each eye's start and end shift by up to this many rows
    dropout_rate: float  # short one-eye losses (1-3 rows) per second

    @property
    def head_origin(self) -> np.ndarray:
        """(3,) head position, world."""
        return np.array([0.0, self.head_height, 0.0])

    @property
    def eye_offsets(self) -> np.ndarray:
        """(2, 3) left and right eye positions in the head frame."""
        h = 0.5 * self.ipd
        return np.array([[-h, 0.0, -self.eye_depth], [h, 0.0, -self.eye_depth]])

    @property
    def eye_rest(self) -> np.ndarray:
        """(2,) [pitch, yaw] the eye sits at in the head when nothing pulls it away."""
        return np.array([self.eye_rest_pitch, self.eye_rest_yaw])

    def noiseless(self) -> ParticipantParams:
        """The same participant without noise, bias, landing error or blinks: for exact geometry checks."""
        return replace(
            self,
            landing_scatter=0.0,
            undershoot=1.0,
            head_wander=0.0,
            drift=0.0,
            tracker_noise=0.0,
            eye_bias=(0.0, 0.0, 0.0, 0.0),
            blink_rate=0.0,
            dropout_rate=0.0,
            explore_probability=0.0,
        )


# Ranges in display units (degrees, milliseconds, per minute, rows); `draw_params` converts.
# Each participant draws every value uniformly, the head's jointly (`HEAD_TRAIT`).
PARAM_RANGES: dict[str, tuple[float, float]] = {
    "ipd": (0.058, 0.070),
    "eye_depth": (0.022, 0.028),
    "head_height": (1.30, 1.40),
    "perception_delay_ms": (80.0, 120.0),
    "latency_min_ms": (150.0, 175.0),
    "latency_max_ms": (210.0, 250.0),
    "saccade_slope_ms_per_deg": (2.0, 2.6),
    "saccade_intercept_ms": (19.0, 24.0),
    "undershoot": (0.88, 0.97),
    "landing_scatter": (0.02, 0.06),
    "pursuit_gain": (0.75, 0.95),
    "catch_up_threshold_deg": (0.8, 1.8),
    "eye_range_yaw_deg": (26.0, 36.0),
    "eye_range_up_deg": (20.0, 28.0),
    "eye_range_down_deg": (26.0, 34.0),
    "eye_rest_pitch_deg": (-6.0, 2.0),
    "eye_rest_yaw_deg": (-2.0, 2.0),
    "head_threshold_deg": (10.0, 25.0),
    "head_residual_deg": (5.0, 11.0),
    "head_gain_yaw": (0.5, 1.0),
    "head_gain_pitch": (0.4, 0.8),
    "head_pursuit_gain": (0.1, 0.6),
    "head_lag_ms": (20.0, 100.0),
    "head_duration_base_ms": (350.0, 700.0),
    "head_duration_slope_ms_per_deg": (6.0, 12.0),
    "head_wander_deg": (0.5, 1.5),
    "head_wander_tau_ms": (600.0, 1500.0),
    "drift_deg": (0.1, 0.3),
    "drift_tau_ms": (200.0, 500.0),
    "tracker_noise_deg": (0.12, 0.28),
    "eye_bias_deg": (0.3, 1.0),  # s.d. per axis of the calibration error both eyes share
    "eye_disparity_deg": (0.8, 2.2),  # size of the error between the eyes (random direction)
    "search_scale_deg": (30.0, 80.0),
    "explore_probability": (0.1, 0.5),
    "explore_fixation_ms": (150.0, 350.0),
    "give_up_s": (1.5, 3.0),
    "blink_rate_per_min": (2.0, 24.0),
    "blink_rows_min": (8.0, 11.0),
    "blink_rows_max": (16.0, 22.0),
    "long_blink_probability": (0.0, 0.15),
    "blink_both_probability": (0.5, 0.85),
    "blink_eye_jitter": (1.0, 4.0),
    "dropout_rate_per_min": (15.0, 60.0),
}


# Head parameters that follow the participant's head-movement trait: +1 grows with it, -1 shrinks.
HEAD_TRAIT: dict[str, int] = {
    "head_threshold_deg": -1,
    "head_residual_deg": -1,
    "head_gain_yaw": 1,
    "head_gain_pitch": 1,
    "head_pursuit_gain": 1,
    "head_duration_base_ms": -1,
    "head_duration_slope_ms_per_deg": -1,
}
TRAIT_JITTER = 0.15  # each trait-bound value strays up to this fraction of its range from the trait


def draw_params(
    rng: np.random.Generator, ranges: dict[str, tuple[float, float]] | None = None
) -> ParticipantParams:
    """Draw one participant: each value in its range (`PARAM_RANGES` unless given).

    The head parameters share one latent trait, from eye-movers to head-movers (people differ
    consistently in how much they turn the head, Fuller 1992): each sits at the trait's place in its
    range (`HEAD_TRAIT` gives the direction), plus its own jitter. Every other value is uniform.

    Args:
        rng: the participant's generator (seeded by the caller).
        ranges: replacement ranges, same keys and units as `PARAM_RANGES` (missing keys use them).
    """
    r = PARAM_RANGES | (ranges or {})
    unknown = set(r) - set(PARAM_RANGES)
    if unknown:
        raise ValueError(f"unknown parameter ranges {sorted(unknown)}")
    trait = float(rng.uniform())
    place = {k: float(rng.uniform()) for k in r}
    for k, sign in HEAD_TRAIT.items():
        at = trait if sign > 0 else 1.0 - trait
        place[k] = float(np.clip(at + TRAIT_JITTER * (2.0 * place[k] - 1.0), 0.0, 1.0))
    u = {k: lo + place[k] * (hi - lo) for k, (lo, hi) in r.items()}
    common = rng.normal(0.0, u["eye_bias_deg"] * _DEG, size=2)
    phi = float(rng.uniform(0.0, 2.0 * np.pi))
    half = 0.5 * u["eye_disparity_deg"] * _DEG * np.array([np.sin(phi), np.cos(phi)])  # [pitch, yaw]
    (lp, ly), (rp, ry) = common - half, common + half
    return ParticipantParams(
        ipd=u["ipd"],
        eye_depth=u["eye_depth"],
        head_height=u["head_height"],
        perception_delay=u["perception_delay_ms"] * _MS,
        latency_min=u["latency_min_ms"] * _MS,
        latency_max=u["latency_max_ms"] * _MS,
        saccade_slope=u["saccade_slope_ms_per_deg"] * _MS / _DEG,
        saccade_intercept=u["saccade_intercept_ms"] * _MS,
        undershoot=u["undershoot"],
        landing_scatter=u["landing_scatter"],
        pursuit_gain=u["pursuit_gain"],
        catch_up_threshold=u["catch_up_threshold_deg"] * _DEG,
        eye_range_yaw=u["eye_range_yaw_deg"] * _DEG,
        eye_range_up=u["eye_range_up_deg"] * _DEG,
        eye_range_down=u["eye_range_down_deg"] * _DEG,
        eye_rest_pitch=u["eye_rest_pitch_deg"] * _DEG,
        eye_rest_yaw=u["eye_rest_yaw_deg"] * _DEG,
        head_threshold=u["head_threshold_deg"] * _DEG,
        head_residual=u["head_residual_deg"] * _DEG,
        head_gain_yaw=u["head_gain_yaw"],
        head_gain_pitch=u["head_gain_pitch"],
        head_pursuit_gain=u["head_pursuit_gain"],
        head_lag=u["head_lag_ms"] * _MS,
        head_duration_base=u["head_duration_base_ms"] * _MS,
        head_duration_slope=u["head_duration_slope_ms_per_deg"] * _MS / _DEG,
        head_wander=u["head_wander_deg"] * _DEG,
        head_wander_tau=u["head_wander_tau_ms"] * _MS,
        drift=u["drift_deg"] * _DEG,
        drift_tau=u["drift_tau_ms"] * _MS,
        tracker_noise=u["tracker_noise_deg"] * _DEG,
        eye_bias=(float(lp), float(ly), float(rp), float(ry)),
        search_scale=u["search_scale_deg"] * _DEG,
        explore_probability=u["explore_probability"],
        explore_fixation=u["explore_fixation_ms"] * _MS,
        give_up=u["give_up_s"],
        blink_rate=u["blink_rate_per_min"] / 60.0,
        blink_rows_min=round(u["blink_rows_min"]),
        blink_rows_max=round(u["blink_rows_max"]),
        long_blink_probability=u["long_blink_probability"],
        blink_both_probability=u["blink_both_probability"],
        blink_eye_jitter=round(u["blink_eye_jitter"]),
        dropout_rate=u["dropout_rate_per_min"] / 60.0,
    )


def params_as_dict(params: ParticipantParams) -> dict[str, object]:
    """Field name -> value (for reports and the CLI's participant summary)."""
    return {f.name: getattr(params, f.name) for f in fields(params)}


# --- Movement laws -------------------------------------------------------------------------------

MIN_JERK_PEAK = 1.875  # peak / mean velocity of the minimum-jerk profile


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk position profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ clipped to [0, 1] (Flash & Hogan 1985)."""
    t = np.minimum(np.maximum(tau, 0.0), 1.0)  # np.clip's numbers, at half its call overhead
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


HEAD_TAIL = 2.0  # a head movement's profile runs to 2 nominal durations (its slow final approach)
_HEAD_RATE = 4.0  # time constants per nominal duration: ~91% of the way at D, peak 1.47·A/D


def head_profile(tau: np.ndarray) -> np.ndarray:
    """Head movement position profile over τ = t / D: a critically damped approach,
    1 − e^(−x)(1 + x) with x = 4τ (second-order head plant, Zangemeister & Stark 1981), scaled to
    reach exactly 1 at τ = HEAD_TAIL (99.7% of the way). The long low-speed tail is why real heads
    are rarely still."""
    x = _HEAD_RATE * np.minimum(np.maximum(tau, 0.0), HEAD_TAIL)
    end = _HEAD_RATE * HEAD_TAIL
    return (1.0 - np.exp(-x) * (1.0 + x)) / (1.0 - np.exp(-end) * (1.0 + end))


def saccade_duration(amplitude: float | np.ndarray, params: ParticipantParams) -> np.ndarray:
    """Main-sequence duration (s) of a saccade of `amplitude` radians: slope·A + intercept."""
    return params.saccade_slope * np.abs(amplitude) + params.saccade_intercept


def saccade_peak_velocity(amplitude: float | np.ndarray, params: ParticipantParams) -> np.ndarray:
    """Peak velocity (rad/s) = 1.875·A / D(A): rises with amplitude, saturates at 1.875 / slope."""
    a = np.abs(amplitude)
    return MIN_JERK_PEAK * a / saccade_duration(a, params)


def head_duration(amplitude: float | np.ndarray, params: ParticipantParams) -> np.ndarray:
    """Nominal duration D (s) of a head movement of `amplitude` radians: d0 + d1·A (slower than the
    eye's); see `head_profile` for the shape."""
    return params.head_duration_base + params.head_duration_slope * np.abs(amplitude)


def head_shift(offset: np.ndarray, params: ParticipantParams) -> np.ndarray:
    """The head movement (Δpitch, Δyaw) for an eye offset (beyond its rest position) of `offset`.

    Zero inside the dead zone |E| <= threshold; beyond it A_h = g·(|E| − r) along E, per-axis gains,
    so the head's share of the shift, g·(1 − r/|E|), rises with eccentricity.
    """
    e = np.asarray(offset, dtype=np.float64)
    norm = float(np.hypot(e[0], e[1]))
    if norm <= params.head_threshold:
        return np.zeros(2)
    gains = np.array([params.head_gain_pitch, params.head_gain_yaw])
    return gains * (norm - params.head_residual) * e / norm
