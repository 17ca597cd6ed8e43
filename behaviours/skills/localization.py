"""Monte Carlo localization (the design document's particle filter, after Thrun, Burgard and Fox).

Each update: move every particle by the encoder displacement with odometry noise; weigh it by how
well it explains the sonar ranges and the depth fiducials; resample (systematically) only when
the effective sample size falls low. Two measurement models:

- `document`: p = (sum of squared deviations between measured and expected ranges)^-alpha, the
  expected ranges ray-cast in the robot's map;
- `likelihood`: AMCL's likelihood field, each beam's end point scored by a Gaussian of its distance
  to the nearest wall, mixed with a uniform floor for unexplained readings.

The document's step 3: when even the best particle explains the readings badly, the correction is
skipped (the particles move by odometry alone) and the readings are flagged as an unmapped obstacle
for the mapper. Resetting spreads the particles uniformly over free space; AMCL-style random
particle injection is an option.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from ...maps.grid import OccupancyGrid, compiled_kernels
from .range_model import document_log_likelihood
from .settings import LocalizationParams

ROBOT_CLEARANCE_M = 0.19


@dataclass
class Beams:
    """Range readings in the robot frame: mount x, y, direction, measured range, the sensor's
    maximum (readings at or past it say nothing about walls and are left out), and half the beam's
    cone (a sonar reports the nearest echo anywhere in it; 0 for a depth fiducial)."""

    x: np.ndarray
    y: np.ndarray
    angle: np.ndarray
    range: np.ndarray
    max_range: np.ndarray
    spread: np.ndarray

    @classmethod
    def empty(cls) -> Beams:
        z = np.zeros(0)
        return cls(z, z, z, z, z, z)

    def __len__(self) -> int:
        return len(self.range)

    def valid(self) -> Beams:
        keep = np.isfinite(self.range) & (self.range < self.max_range)
        return Beams(*(getattr(self, f)[keep] for f in _BEAM_FIELDS))

    def thinned(self, most: int) -> Beams:
        """At most `most` beams, evenly spread over the list (AMCL's max_beams)."""
        if len(self) <= most:
            return self
        keep = np.linspace(0, len(self) - 1, most).round().astype(int)
        return Beams(*(getattr(self, f)[keep] for f in _BEAM_FIELDS))

    @staticmethod
    def concat(*parts: Beams) -> Beams:
        return Beams(*(np.concatenate([getattr(p, f) for p in parts]) for f in _BEAM_FIELDS))


_BEAM_FIELDS = ("x", "y", "angle", "range", "max_range", "spread")


@dataclass(frozen=True)
class UpdateResult:
    corrected: bool
    best_rms_m: float
    unmapped: bool
    resampled: bool
    relocalized: bool = False  # a global check found the robot elsewhere and moved the particles there


CAST_MARGIN_M = 0.01  # a ray goes this much past the capped deviation, far above float32 rounding


_LEGACY = threading.local()


def _legacy_generator() -> np.random.RandomState:
    """This thread's legacy generator, made once (re-seeding it costs 2 us, making one 130 us)."""
    state = getattr(_LEGACY, "state", None)
    if state is None:
        state = _LEGACY.state = np.random.RandomState()
    return state


def _systematic(weights: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
    """Systematic resampling (the indexes filterpy's `systematic_resample` gives, found by a sorted
    search instead of its Python loop, without importing it and scipy): one offset, drawn from the
    run's generator (a fixed seed without one, a draw only for display), then N evenly spaced picks."""
    seed = int(rng.integers(0, 2**32 - 1)) if rng is not None else 12345
    legacy = _legacy_generator()
    legacy.seed(seed)
    offset = legacy.random_sample()  # the draw filterpy made after np.random.seed
    n = len(weights)
    positions = (offset + np.arange(n)) / n
    index = np.searchsorted(np.cumsum(weights), positions, side="right")
    return np.minimum(index, n - 1).astype(np.int32)  # a rounding short of 1 in the sum stays on the last


_CONE_EDGES = np.array([0.0, -1.0, 1.0])  # a cone's centre and edges, in spreads


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


class ParticleFilter:
    def __init__(self, grid: OccupancyGrid, params: LocalizationParams, rng: np.random.Generator):
        self.grid = grid
        self.params = params
        self.rng = rng
        n = params.particles
        self.particles = np.zeros((n, 3))
        self.log_w = np.zeros(n)
        self.weights = np.full(n, 1.0 / n)
        self.best_index = 0
        self.bad_since: float | None = None
        self.obstacle_since: float | None = None  # since when misses have been excused as one obstacle
        self.w_slow = self.w_fast = 0.0
        self.travel = (0.0, 0.0)  # distance and turn since the last correction
        self.fit = 0.0  # running share of beams the best particle leaves unexplained
        self._was_lost = False
        self.score = np.zeros(n)  # each particle's summed log-likelihood since its cloud was spread
        self.search: ParticleFilter | None = None  # a global check in progress (see _check_globally)
        self.search_since = 0.0
        self.search_ended: float | None = None
        self.checks = self.relocalizations = 0

    # ---- initialisation ----------------------------------------------------------------------

    def reset_at(self, pose: tuple[float, float, float], spread_xy: float = 0.05, spread_theta: float = 0.05):
        """Particles round `pose`: a new start, so how badly the readings fit is forgotten."""
        self.particles = self._round(pose, spread_xy, spread_theta, self.params.particles)
        self._uniform_weights()
        self._forget_fit()
        self.search = None

    def respread(self, spread_xy: float, spread_theta: float, keep: float = 0.5) -> None:
        """After a bump: `keep` of the particles drawn from the cloud as it is (a bump rarely moves the
        robot off its estimate), the rest spread round the estimate by `spread_xy` (m) and
        `spread_theta` (rad), for wheels that slipped. How badly the readings fit is kept."""
        pose, _ = self.estimate()
        n = self.params.particles
        k = round(keep * n)
        pick = self.rng.choice(len(self.weights), k, p=self.weights) if k else np.zeros(0, dtype=int)
        kept_score = self.score[pick]
        self.particles = np.vstack([self.particles[pick], self._round(pose, spread_xy, spread_theta, n - k)])
        self._uniform_weights()
        # the new particles take the best kept history, which can only flatter the tracked cloud in a check
        self.score = np.concatenate([kept_score, np.full(n - k, kept_score.max() if k else 0.0)])

    def _round(self, pose, spread_xy: float, spread_theta: float, n: int) -> np.ndarray:
        """n particles drawn round a pose."""
        return np.column_stack(
            [
                pose[0] + self.rng.normal(0, spread_xy, n),
                pose[1] + self.rng.normal(0, spread_xy, n),
                _wrap(pose[2] + self.rng.normal(0, spread_theta, n)),
            ]
        )

    def reset_uniform(self) -> None:
        """The collision state's reset: particles spread over the free space the robot fits in.

        More particles cover the whole arena than are needed to track one pose (AMCL adapts its
        count with KLD sampling); resampling brings the count back down once they agree."""
        self.particles = self._random_free(max(self.params.global_particles, self.params.particles))
        self._uniform_weights()
        self._forget_fit(keep_lost=True)
        self.search = None

    def _random_free(self, n: int) -> np.ndarray:
        free = np.argwhere(self.grid.distance > ROBOT_CLEARANCE_M)
        pick = free[self.rng.integers(0, len(free), n)]
        x, y = self.grid.cell_centre(pick[:, 0], pick[:, 1])
        jitter = self.rng.uniform(-0.5, 0.5, (n, 2)) * self.grid.resolution
        return np.column_stack([x + jitter[:, 0], y + jitter[:, 1], self.rng.uniform(-np.pi, np.pi, n)])

    def _forget_fit(self, keep_lost: bool = False) -> None:
        """A new start: how badly the readings fitted is forgotten (and whether lost, unless kept)."""
        self.bad_since = self.obstacle_since = None
        self.fit = 0.0
        if not keep_lost:
            self._was_lost = False

    def _thin(self, index: np.ndarray) -> np.ndarray:
        """A resampled index cut evenly to the tracking count (a global cloud is larger)."""
        return index[:: max(1, len(index) // self.params.particles)][: self.params.particles]

    def _uniform_weights(self) -> None:
        n = len(self.particles)
        self.weights = np.full(n, 1.0 / n)
        self.log_w = np.zeros(n)
        self.score = np.zeros(n)

    # ---- motion ------------------------------------------------------------------------------

    def predict(self, d_left: float, d_right: float, wheel_base: float) -> None:
        """Move every particle by the wheels' travel (metres), with odometry noise."""
        d = (d_left + d_right) / 2
        dth = (d_right - d_left) / wheel_base
        if abs(d) < 1e-6 and abs(dth) < 1e-6:
            return
        self.travel = (self.travel[0] + abs(d), self.travel[1] + abs(dth))
        if self.search is not None:
            self.search.predict(d_left, d_right, wheel_base)
        p = self.params
        n = len(self.particles)
        d_n = d + self.rng.normal(0, p.odom_trans * abs(d) + p.odom_cross * abs(dth), n)
        th_n = dth + self.rng.normal(0, p.odom_rot * abs(dth) + p.odom_cross * abs(d), n)
        mid = self.particles[:, 2] + th_n / 2
        self.particles[:, 0] += d_n * np.cos(mid)
        self.particles[:, 1] += d_n * np.sin(mid)
        self.particles[:, 2] = _wrap(self.particles[:, 2] + th_n)

    # ---- measurement -------------------------------------------------------------------------

    def _endpoint_miss(self, particles: np.ndarray, beams: Beams) -> np.ndarray:
        """For each particle and beam, the distance from the beam's end point to the nearest wall
        (for a cone, the best of its centre and its two edges)."""
        c, s = np.cos(particles[:, 2:3]), np.sin(particles[:, 2:3])
        ox = particles[:, 0:1] + c * beams.x - s * beams.y
        oy = particles[:, 1:2] + s * beams.x + c * beams.y
        ks = _CONE_EDGES if beams.spread.any() else _CONE_EDGES[:1]  # centre and both edges, in one lookup
        ang = particles[:, 2:3] + beams.angle + (ks[:, None] * beams.spread)[:, None, :]
        return self.grid.clearance(ox + beams.range * np.cos(ang), oy + beams.range * np.sin(ang)).min(axis=0)

    def _expected(self, particles: np.ndarray, beams: Beams, beyond: float | None = None) -> np.ndarray:
        """Expected ranges, ray-cast in the robot's map; a cone's is the nearest of its centre and
        its two edges (cast only for the beams that have a cone). With `beyond`, a ray stops that far
        past its beam's reading: the caller caps deviations below that, so further is the same."""
        c, s = np.cos(particles[:, 2:3]), np.sin(particles[:, 2:3])
        ox = particles[:, 0:1] + c * beams.x - s * beams.y
        oy = particles[:, 1:2] + s * beams.x + c * beams.y
        heading = particles[:, 2:3] + beams.angle
        reach = np.full(len(beams), float(beams.max_range.max()))
        if beyond is not None:
            reach = np.minimum(reach, beams.range + beyond)
        cone = np.nonzero(beams.spread > 0)[0]
        if not cone.size:
            return self.grid.cast(ox, oy, heading, reach)
        n, edge = len(beams), beams.spread[cone]  # the centres, then both edges of the cones, in one cast
        rays = self.grid.cast(
            np.concatenate([ox, ox[:, cone], ox[:, cone]], axis=1),
            np.concatenate([oy, oy[:, cone], oy[:, cone]], axis=1),
            np.concatenate([heading, heading[:, cone] - edge, heading[:, cone] + edge], axis=1),
            np.concatenate([reach, reach[cone], reach[cone]]),
        )
        ranges = rays[:, :n]
        ranges[:, cone] = np.minimum(np.minimum(ranges[:, cone], rays[:, n : n + cone.size]), rays[:, n + cone.size :])
        return ranges

    def log_likelihood(self, particles: np.ndarray, beams: Beams) -> np.ndarray:
        p = self.params
        if p.model == "document":
            if compiled_kernels():  # one fused pass, the numpy lines below to float rounding
                reach = np.minimum(beams.max_range.max(), beams.range + (p.max_deviation_m + CAST_MARGIN_M))
                return document_log_likelihood(self.grid, particles, beams, reach, p.max_deviation_m, p.alpha)
            expected = self._expected(particles, beams, beyond=p.max_deviation_m + CAST_MARGIN_M)
            dev = np.minimum(np.abs(expected - beams.range), p.max_deviation_m)
            sq = (dev**2).sum(axis=1)  # capped: one reading off an unmapped wall must not outvote the rest
            return -p.alpha * np.log(sq + 1e-4)
        miss = self._endpoint_miss(particles, beams)
        hit = np.exp(-0.5 * (miss / p.sigma_hit) ** 2)
        return np.log((1 - p.z_rand) * hit + p.z_rand).sum(axis=1)

    def correction_due(self) -> bool:
        """Whether `update` would weigh readings now: the robot has moved enough since the last correction."""
        return self.travel[0] >= self.params.update_min_m or self.travel[1] >= self.params.update_min_rad

    def update(self, beams: Beams, t: float, force: bool = False) -> UpdateResult:
        """Weigh the particles by the readings. Skipped until the robot has moved enough since the
        last correction (the same readings from the same place are not new evidence)."""
        beams = beams.valid().thinned(self.params.max_beams)
        if len(beams) < 2 or not (self.correction_due() or force):
            return UpdateResult(False, 0.0, False, False)
        self.travel = (0.0, 0.0)
        log_l = self.log_likelihood(self.particles, beams)
        # The footprint cannot overlap a wall: particles whose centre is closer to one than the
        # half-side are unlikely whatever the ranges say (this keeps a robot scraping along a wall
        # that no sensor faces from drifting into it on odometry).
        inside = self.grid.clearance(self.particles[:, 0], self.particles[:, 1]) < self.params.footprint_clearance_m
        log_l = np.where(inside, log_l - 8.0, log_l)
        self.score += log_l
        best = int(np.argmax(log_l))
        misses = self._endpoint_miss(self.particles[best : best + 1], beams)[0]
        rms = float(np.sqrt(np.mean(misses**2)))
        # Lost or not is judged on the share of beams the best particle leaves unexplained: a wall
        # the map lacks spoils a few beams (the RMS flags those for mapping); a wrong pose, most.
        missed = misses > self.params.explained_m
        if self.params.global_check and self._check_globally(beams, log_l, float(np.mean(missed)), t):
            return UpdateResult(True, rms, False, True, relocalized=True)
        one_obstacle = self._one_unmapped_obstacle(beams, missed, best, t)
        unexplained = 0.0 if one_obstacle else float(np.mean(missed))
        self.fit += 0.2 * (unexplained - self.fit)
        if rms > self.params.bad_fit_m:  # step 3: nothing fits; an obstacle the map lacks
            if not one_obstacle:
                self.bad_since = t if self.bad_since is None else self.bad_since
            # ... if only a minority of beams miss: most missing is a wrong pose, and mapping what a
            # wrong pose sees would write false walls that then "explain" it
            return UpdateResult(False, rms, one_obstacle or unexplained < self.params.lost_unexplained, False)
        self.bad_since = None
        self.best_index = best
        if self.params.inject:
            mean_beam = float(np.exp(np.mean(log_l) / len(beams)))
            self.w_slow += 0.001 * (mean_beam - self.w_slow) if self.w_slow else mean_beam
            self.w_fast += 0.1 * (mean_beam - self.w_fast) if self.w_fast else mean_beam
        if self.params.anneal and self._spread() > self.params.lost_spread_m:
            log_l = log_l * self.params.anneal  # while the cloud is wide, trust each update less
        self.log_w = self.log_w + log_l
        self.log_w -= self.log_w.max()
        w = np.exp(self.log_w)
        self.weights = w / w.sum()
        resampled = False
        n_eff = 1.0 / np.sum(self.weights**2)
        if n_eff < self.params.resample_ratio * len(self.weights):
            index = _systematic(self.weights, self.rng)
            if len(index) > self.params.particles and self._spread() < 2 * self.params.lost_spread_m:
                index = self._thin(index)
            self.particles = self.particles[index]
            score = self.score[index]
            self.best_index = int(np.searchsorted(index, best)) if best in index else 0
            self._uniform_weights()
            self.score = score  # a particle's history goes with it
            resampled = True
            if self.params.inject and self.w_slow > 0:
                share = max(0.0, 1.0 - self.w_fast / self.w_slow)
                k = int(self.rng.binomial(len(self.particles), min(share, 0.5)))
                if k:
                    self.particles[self.rng.choice(len(self.particles), k, replace=False)] = self._random_free(k)
        return UpdateResult(True, rms, one_obstacle, resampled)

    def _check_globally(self, beams: Beams, log_l: np.ndarray, unexplained: float, t: float) -> bool:
        """The kidnapped robot's way back: a pose in doubt (lost, or most beams of one update
        unexplained) starts a search over the whole map, a second filter spread uniformly that
        weighs the same readings. A wrong pose can fit again within seconds (a maze repeats), so the
        fit alone cannot clear the doubt; history does. Each particle carries the summed log-likelihood of
        its history (`score`, reset in the tracked cloud when the search starts). Once the search
        has converged, and has run for `check_min_s`, its pose replaces the tracked one if it lies
        elsewhere and its best history beats the tracked cloud's best by `check_margin`. Returns
        whether the pose was replaced."""
        p = self.params
        if self.search is None:
            doubt = self._was_lost or (len(beams) >= 6 and unexplained > p.doubt_unexplained)
            rested = self.search_ended is None or t - self.search_ended >= p.check_min_s
            if not (doubt and rested):
                return False
            self.search = ParticleFilter(self.grid, p.model_copy(update={"global_check": False}), self.rng)
            self.search.reset_uniform()
            self.search_since = t
            self.score = log_l.copy()  # the tracked histories count from the readings that raised the doubt
            self.checks += 1
        search = self.search
        search.grid = self.grid
        search.update(beams, t, force=True)
        age = t - self.search_since
        if age >= p.check_min_s and search._spread() < 0.1:
            theirs, _ = search.estimate()
            mine, _ = self.estimate()
            apart = math.hypot(theirs[0] - mine[0], theirs[1] - mine[1]) > 0.3 or abs(_wrap(theirs[2] - mine[2])) > 0.5
            if not apart:
                self._end_check(t)  # the search agrees: the doubt is cleared
            elif float(search.score.max() - self.score.max()) > p.check_margin:
                self._take(search)
                self._end_check(t)
                return True
        if age > p.check_window_s:
            self._end_check(t)
        return False

    def _take(self, search: ParticleFilter) -> None:
        """The search's cloud becomes the tracked one: the robot was found elsewhere."""
        self.particles = search.particles[self._thin(_systematic(search.weights, self.rng))].copy()
        self._uniform_weights()
        self._forget_fit()
        self.relocalizations += 1

    def _end_check(self, t: float) -> None:
        self.search, self.search_ended = None, t

    def _one_unmapped_obstacle(self, beams: Beams, missed: np.ndarray, best: int, t: float) -> bool:
        """Whether the missed beams are one obstacle the map lacks (a hidden wall filling the camera's
        view) rather than a wrong pose, which misses all round: all in one direction, the beams the
        other ways fitting, most of them short of the mapped walls. Such misses are left to mapping
        (which only a localized robot may do) and not counted against the pose, for at most
        `obstacle_excuse_s`: mapping resolves a real obstacle quickly, while a wrong pose that
        looks like one (a kidnap) goes on looking like it. A robot already lost gets no
        excuse: a wrong pose that fits all but one way is still wrong."""
        if self._was_lost or not _one_obstacle(beams.angle, missed):
            if not missed.any():
                self.obstacle_since = None
            return False
        expected = self._expected(self.particles[best : best + 1], beams)[0]
        if (beams.range[missed] < expected[missed] - self.params.explained_m).mean() < 0.5:
            return False
        self.obstacle_since = t if self.obstacle_since is None else self.obstacle_since
        return t - self.obstacle_since <= self.params.obstacle_excuse_s

    # ---- estimates ---------------------------------------------------------------------------

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The pose (the best particle or the weighted mean, circular in theta) and its covariance."""
        w = self.weights
        mean_x = float(np.dot(w, self.particles[:, 0]))
        mean_y = float(np.dot(w, self.particles[:, 1]))
        mean_th = math.atan2(
            float(np.dot(w, np.sin(self.particles[:, 2]))), float(np.dot(w, np.cos(self.particles[:, 2])))
        )
        mean = np.array([mean_x, mean_y, mean_th])
        dev = self.particles - mean
        dev[:, 2] = _wrap(dev[:, 2])
        cov = (dev * w[:, None]).T @ dev
        if self.params.estimate == "best":
            return self.particles[self.best_index].copy(), cov
        return mean, cov

    def _spread(self) -> float:
        w = self.weights
        mx, my = float(np.dot(w, self.particles[:, 0])), float(np.dot(w, self.particles[:, 1]))
        return math.sqrt(float(np.dot(w, (self.particles[:, 0] - mx) ** 2 + (self.particles[:, 1] - my) ** 2)))

    def is_lost(self, t: float) -> bool:
        spread = self._spread()
        bad = self.bad_since is not None and t - self.bad_since >= self.params.lost_after_bad_s
        # hysteresis on the fit: lost above lost_unexplained, found again only below a third of it, so
        # that a wrong pose which happens to fit for a moment (a kidnapped robot in a symmetric arena)
        # does not reset how long the robot has been lost
        limit = self.params.lost_unexplained / 3 if self._was_lost else self.params.lost_unexplained
        self._was_lost = spread > self.params.lost_spread_m or bad or self.fit > limit
        return self._was_lost

    def thinned(self, k: int = 100) -> list[list[float]]:
        """A few particles for the viewer (a systematic draw, so they show the distribution)."""
        index = _systematic(self.weights, None)[:: max(1, len(self.weights) // k)]
        return [[round(float(v), 3) for v in self.particles[i]] for i in index]


def _one_obstacle(angles: np.ndarray, missed: np.ndarray, sector: float = 0.6, beyond: float = 0.9) -> bool:
    """Whether the missed beams all point within `sector` radians of one direction while some beam
    more than `beyond` from it fits the map (a side sonar, say)."""
    if not missed.any() or missed.all():
        return False
    a = angles[missed]
    centre = math.atan2(float(np.sin(a).mean()), float(np.cos(a).mean()))
    if np.abs(_wrap(a - centre)).max() > sector:
        return False
    return bool((~missed & (np.abs(_wrap(angles - centre)) > beyond)).any())
