"""Seeded, temporally correlated noise models of the oracle front-end (docs/design.md section 6).

The parameters are frozen dataclasses grouped in :class:`OracleNoise`; a component set to
``None`` is switched off (the oracle then passes that part of the ground truth unchanged).
Defaults are fitted to the real detector outputs of ``shared/data/kitti_tracking_train`` with::

    python -m motslam.frontends.fit_noise --kitti-root /work/shared/data/kitti_tracking_train

(RRC 2D car detections at score >= 0.9 against label_02 Car/Van, sequences 0000-0010; FCOS3D
monocular boxes against label_02 on sequence 0002). Depth follows BTS's published AbsRel.

Every random quantity is drawn from a generator keyed by ``(seed, stream, key...)``
(:func:`keyed_rng`), and temporal processes are generated per track (or per sequence) over the
whole sequence at once, so frame ``i`` gives the same result whatever the access order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy import ndimage, optimize, signal, special

FloatArray = npt.NDArray[np.float64]

#: Stream ids of :func:`keyed_rng` (one per noise source, so sources never share draws).
STREAM_DEPTH = 1
STREAM_TRACK = 2
STREAM_FALSE_POSITIVE = 3


def keyed_rng(seed: int, stream: int, *keys: int) -> np.random.Generator:
    """A generator determined by ``(seed, stream, *keys)`` (all non-negative integers)."""
    entropy = [int(seed), int(stream), *(int(k) for k in keys)]
    if any(v < 0 for v in entropy):
        raise ValueError(f"keyed_rng: expected non-negative seed and keys, got {entropy}")
    return np.random.default_rng(np.random.SeedSequence(entropy))


def ar1(rng: np.random.Generator, n: int, rho: float, size: tuple[int, ...] = ()) -> FloatArray:
    """A stationary AR(1) process of unit variance: ``(n, *size)``, lag-1 autocorrelation rho."""
    if not -1.0 < rho < 1.0:
        raise ValueError(f"rho: expected a value in (-1, 1), got {rho}")
    innovations = rng.standard_normal((n, *size))
    if n == 0:
        return innovations
    innovations[1:] *= math.sqrt(1.0 - rho * rho)  # x_0 ~ N(0, 1): stationary from the start
    return np.asarray(signal.lfilter([1.0], [1.0, -rho], innovations, axis=0), dtype=np.float64)


def lognormal_sigma_for_abs_rel(abs_rel: float) -> float:
    """The sigma s with E|exp(X) - 1| = abs_rel for X ~ N(0, s^2).

    E|exp(X) - 1| = exp(s^2 / 2) * (2 Phi(s) - 1) = exp(s^2 / 2) * erf(s / sqrt 2).
    """
    if abs_rel <= 0.0:
        return 0.0

    def f(s: float) -> float:
        return float(math.exp(0.5 * s * s) * special.erf(s / math.sqrt(2.0)) - abs_rel)

    return float(optimize.brentq(f, 1e-9, 5.0))


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class DepthNoise:
    """Dense depth degradation (BTS-like).

    Only ``abs_rel`` and ``max_depth`` come from BTS (its published table and its output
    cap); the spatial/temporal structure and the edge bleeding are design choices, as no
    BTS output is available here to fit them. The defaults give BTS's mean error with lighter
    tails (docs/experiments.md, The oracle's noise fitted to the real detectors).

    Attributes:
        abs_rel: AbsRel of the multiplicative error field alone (BTS DenseNet-161 on the
            KITTI Eigen split: 0.060). The field is ``exp(X)``, X Gaussian, median-unbiased.
        global_share: share of the variance of X in a per-frame global scale term (the
            rest is a spatially smooth field).
        correlation_px: spatial correlation length of the smooth field (pixels; the field's
            correlation between two pixels this far apart is exp(-1)).
        temporal_rho: lag-1 autocorrelation in time of both terms (the same scene gives
            nearly the same error in the next frame).
        bleed_px: half-width of the band around depth discontinuities whose depth is
            replaced by a local average (foreground and background mixed); 0 disables.
        edge_ratio: neighbouring depths differing by more than this factor mark an edge.
        max_depth: predicted depth above this (BTS's output cap, metres) becomes 0 = none.
    """

    abs_rel: float = 0.060
    global_share: float = 0.3
    correlation_px: float = 120.0
    temporal_rho: float = 0.9
    bleed_px: int = 3
    edge_ratio: float = 1.15
    max_depth: float = 80.0


@dataclass(frozen=True)
class Box2DNoise:
    """Per-track AR(1) errors of the four box edges, as fractions of the box height.

    Fitted on RRC (score >= 0.9) vs label_02 Car/Van, untruncated unoccluded matches.

    Attributes:
        bias: mean error of x1, y1, x2, y2 (median of the fit; detector boxes sit slightly
            right/down of the labels).
        sigma: standard deviation of x1, y1, x2, y2 errors (fraction of box height).
        rho: AR(1) coefficient of each edge's error: the value that re-measures as RRC's
            lag-1 autocorrelation of the centre error, whose per-track estimate is biased low
            on short tracks with gaps (``fit_noise``: rho_fitted_to_lag1_median).
        vertical_corr: correlation between the y1 and y2 errors (RRC: 0.56).
        track_scale_sd: sd of the log of a per-track scale of the errors (some tracks are
            much worse than others: heavy tails of the pooled errors).
        occluded_scale: error multiplier for occluded (>= 1) or truncated objects.
    """

    # fit_noise: edge_*_bias, edge_*_sd, rho_fitted_to_lag1_median, vertical_corr,
    # track_scale_sd, occluded_scale
    bias: tuple[float, float, float, float] = (0.0101, 0.0094, 0.0029, 0.0151)
    sigma: tuple[float, float, float, float] = (0.0443, 0.0324, 0.0449, 0.0303)
    rho: float = 0.62
    vertical_corr: float = 0.56
    track_scale_sd: float = 0.46
    occluded_scale: float = 1.29


@dataclass(frozen=True)
class MissNoise:
    """Missed detections: a per-track Markov chain with missed runs.

    Each track alternates detected and missed runs; entering a miss run, the run is short
    (geometric, mean ``short_run_mean``) with probability ``short_run_share`` or long
    (mean ``long_run_mean``); the chance to enter is set per frame so that the chain's
    stationary miss rate is ``1 - recall`` of the frame's visibility bucket.

    Recall buckets (RRC Car, score >= 0.9, IoU >= 0.5 with label_02 Car/Van, seqs 0000-0010;
    KITTI tracking truncation levels 0/1/2 (:func:`truncation_level`), occlusion 0/1/2/3),
    first that applies:
    truncated level 2, level 1, occluded >= 2, then occluded 1 / 0 split by box height at
    ``small_height_px``.

    Attributes:
        low_score_share: share of missed frames in which the detector still outputs the
            box with a score below the system's 0.9 threshold (RRC: 0.28).
    """

    # fit_noise: recall_* (RRC), short_run_share / short_run_mean / long_run_mean (EM fit of
    # two geometric laws to the 230 miss runs: mean 6.1, median 2), low_score_share_of_misses
    recall_visible: float = 0.915
    recall_visible_small: float = 0.761
    recall_partly_occluded: float = 0.875
    recall_partly_occluded_small: float = 0.745
    recall_largely_occluded: float = 0.584
    recall_truncated: float = 0.737
    recall_heavily_truncated: float = 0.222
    small_height_px: float = 25.0
    short_run_share: float = 0.79
    short_run_mean: float = 2.25
    long_run_mean: float = 21.0
    low_score_share: float = 0.28

    @property
    def mean_run_length(self) -> float:
        """Mean length of a miss run (frames)."""
        return (
            self.short_run_share * self.short_run_mean
            + (1.0 - self.short_run_share) * self.long_run_mean
        )

    def recall(
        self,
        height: npt.ArrayLike,
        truncated: npt.ArrayLike,
        occluded: npt.ArrayLike,
    ) -> FloatArray:
        """Recall of objects with these box heights (px), truncation and occlusion levels."""
        h = np.asarray(height, dtype=np.float64)
        t = np.asarray(truncated, dtype=np.float64)
        o = np.asarray(occluded, dtype=np.int64)
        small = h < self.small_height_px
        out = np.where(small, self.recall_visible_small, self.recall_visible)
        out = np.where(
            o == 1,
            np.where(small, self.recall_partly_occluded_small, self.recall_partly_occluded),
            out,
        )
        out = np.where(o >= 2, self.recall_largely_occluded, out)
        level = truncation_level(t)
        out = np.where(level == 1, self.recall_truncated, out)
        out = np.where(level >= 2, self.recall_heavily_truncated, out)
        return np.asarray(out, dtype=np.float64)


def truncation_level(truncated: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """KITTI tracking truncation level 0 / 1 / 2 of label values.

    Integer values are levels already (KITTI tracking); a fraction in (0, 1) (KITTI object
    style, as the simulator writes) maps to level 1 below 0.5 and level 2 from 0.5.
    """
    t = np.asarray(truncated, dtype=np.float64)
    fraction = (t > 0) & (t < 1) & (t != np.round(t))
    level = np.clip(np.round(t), 0, 2).astype(np.int64)
    return np.where(fraction, np.where(t < 0.5, 1, 2), level).astype(np.int64)


@dataclass(frozen=True)
class FalsePositiveNoise:
    """False positives: Poisson per frame, car-like boxes near the horizon (RRC unmatched).

    Attributes:
        rate: mean number per frame at 1242x375 (RRC: 239 in 4149 frames, 1.9 % of its
            detections); scaled by image area for other sizes.
        height_median_px, height_log_sd: box height, log-normal (scaled with image height).
        aspect_median, aspect_log_sd: width / height, log-normal.
        bottom_mean, bottom_sd: box bottom row as a fraction of the image height.
    """

    # fit_noise: false_positive_rate_per_frame, fp_*
    rate: float = 0.0576
    height_median_px: float = 30.3
    height_log_sd: float = 0.39
    aspect_median: float = 1.61
    aspect_log_sd: float = 0.27
    bottom_mean: float = 0.562
    bottom_sd: float = 0.051


@dataclass(frozen=True)
class ScoreNoise:
    """Detection scores as ``1 - 10**-u``, u Gaussian clipped to [u_min, u_max].

    u_min = 1 is the 0.9 threshold; u_max = 6 the files' precision (score 0.999999).
    Fitted on RRC (score >= 0.9): matched detections and unmatched ones (false positives).
    Low-score outputs of missed objects get a score uniform in [low_min, threshold).
    """

    # fit_noise: true_u_mean, true_u_sd, false_u_mean, false_u_sd
    true_u_mean: float = 4.94
    true_u_sd: float = 1.31
    false_u_mean: float = 2.51
    false_u_sd: float = 1.17
    u_min: float = 1.0
    u_max: float = 6.0
    low_min: float = 0.1
    threshold: float = 0.9

    def sample(self, rng: np.random.Generator, size: int, true: bool) -> FloatArray:
        """``size`` scores of true (``true``) or false detections, all >= the threshold."""
        return self.from_normal(rng.standard_normal(size), true)

    def from_normal(self, normal: npt.ArrayLike, true: bool = True) -> FloatArray:
        """Scores from standard normal draws (true or false detections)."""
        mean, sd = (
            (self.true_u_mean, self.true_u_sd)
            if true
            else (
                self.false_u_mean,
                self.false_u_sd,
            )
        )
        u = np.clip(mean + sd * np.asarray(normal, dtype=np.float64), self.u_min, self.u_max)
        return np.asarray(1.0 - 10.0**-u, dtype=np.float64)

    def low(self, uniform: npt.ArrayLike) -> FloatArray:
        """Below-threshold scores from uniforms in [0, 1)."""
        u = np.asarray(uniform, dtype=np.float64)
        return np.asarray(self.low_min + (self.threshold - self.low_min) * u, dtype=np.float64)


@dataclass(frozen=True)
class MaskNoise:
    """Instance masks eroded (negative) or dilated (positive) by a per-track AR(1) offset.

    Attributes:
        sd_px: sd of the offset before rounding (pixels).
        max_px: the offset is clipped to [-max_px, max_px].
        rho: lag-1 autocorrelation of the offset.
    """

    sd_px: float = 1.0
    max_px: int = 3
    rho: float = 0.8


@dataclass(frozen=True)
class Box3DNoise:
    """Monocular 3D box errors, per-track AR(1), applied to the box's geometric centre.

    The centre moves along the viewing ray by a relative error of sd ``depth_rel_sd``
    (so by about 5 % of z) and across it by ``lateral_rel_sd`` of z; sizes get a relative
    error ``size_rel_sd``, yaw an error of sd ``yaw_sd_deg``.

    The FCOS3D file of sequence 0002 (``fit_noise``) gives the ray direction error, the yaw
    error and the temporal correlations, but not the depth and size levels: its depth is
    about 1.5x too large and its sizes are nuScenes priors, so those two are the levels of
    docs/design.md section 6 (5 % of z, 5 %; docs/experiments.md, The oracle's noise fitted to
    the real detectors).

    Attributes:
        centre_rho: lag-1 autocorrelation of the centre errors.
        yaw_rho: lag-1 autocorrelation of the yaw error.
        size_rho: lag-1 autocorrelation of the size errors (slowly varying).
        flip_prob: probability per frame of a yaw off by pi (FCOS3D: 9.6 % over all its
            low-score detections; 0 by default as DD3D is far more confident).
    """

    # fit_noise: lateral_rel_sd, yaw_median_abs_deg_score_ge_0.1 / 0.674,
    # depth_rho_fitted_to_lag1, yaw_rho_fitted_to_lag1; depth_rel_sd, size_rel_sd: design.md 6.2
    depth_rel_sd: float = 0.05
    lateral_rel_sd: float = 0.0042
    size_rel_sd: float = 0.05
    yaw_sd_deg: float = 8.0
    centre_rho: float = 0.71
    yaw_rho: float = 0.51
    size_rho: float = 0.9
    flip_prob: float = 0.0


@dataclass(frozen=True)
class OracleNoise:
    """All degradations of the oracle front-end; a component set to None is switched off.

    Attributes:
        min_visible_pixels: objects with fewer visible pixels in ``instances/`` are not
            detected (when the sequence has instance masks); 0 keeps every label row.
    """

    depth: DepthNoise | None = field(default_factory=DepthNoise)
    boxes2d: Box2DNoise | None = field(default_factory=Box2DNoise)
    misses: MissNoise | None = field(default_factory=MissNoise)
    false_positives: FalsePositiveNoise | None = field(default_factory=FalsePositiveNoise)
    scores: ScoreNoise | None = field(default_factory=ScoreNoise)
    masks: MaskNoise | None = field(default_factory=MaskNoise)
    boxes3d: Box3DNoise | None = field(default_factory=Box3DNoise)
    min_visible_pixels: int = 20

    @classmethod
    def off(cls) -> OracleNoise:
        """No degradation at all: the oracle returns the exact ground truth."""
        return cls(
            depth=None,
            boxes2d=None,
            misses=None,
            false_positives=None,
            scores=None,
            masks=None,
            boxes3d=None,
            min_visible_pixels=0,
        )


# --------------------------------------------------------------------------- depth


def _interpolation_matrix(n_out: int, n_nodes: int, spacing: float) -> FloatArray:
    """(n_out, n_nodes) linear interpolation weights of nodes at ``(k - 1) * spacing``."""
    pos = np.arange(n_out, dtype=np.float64) / spacing + 1.0
    lo = np.clip(np.floor(pos).astype(np.int64), 0, n_nodes - 2)
    frac = pos - lo
    out = np.zeros((n_out, n_nodes))
    rows = np.arange(n_out)
    out[rows, lo] = 1.0 - frac
    out[rows, lo + 1] = frac
    return out


class DepthErrorField:
    """The multiplicative depth error ``exp(X_t(u, v))`` of every frame of a sequence.

    X = sigma * (sqrt(g) * G_t + sqrt(1 - g) * F_t(u, v)) with G a unit AR(1) scalar per
    frame and F a unit-variance smooth Gaussian field (white noise on a coarse node grid,
    AR(1) in time, Gaussian-filtered and linearly interpolated to pixels).
    """

    def __init__(
        self, params: DepthNoise, n_frames: int, width: int, height: int, seed: int
    ) -> None:
        self.params = params
        self.sigma = lognormal_sigma_for_abs_rel(params.abs_rel)
        spacing = max(params.correlation_px / 4.0, 1.0)
        self._ny = int(math.ceil(height / spacing)) + 3
        self._nx = int(math.ceil(width / spacing)) + 3
        rng = keyed_rng(seed, STREAM_DEPTH)
        self._global = ar1(rng, n_frames, params.temporal_rho)
        self._nodes = ar1(rng, n_frames, params.temporal_rho, (self._ny, self._nx))
        self._Ay = _interpolation_matrix(height, self._ny, spacing)
        self._Ax = _interpolation_matrix(width, self._nx, spacing)
        # Gaussian filter of sigma 2 nodes: correlation exp(-d^2 / (4 * 2^2)) at d nodes,
        # i.e. exp(-1) at d = 4 nodes = correlation_px; unit variance after dividing by the
        # kernel's L2 norm (wrap mode keeps it stationary).
        delta = np.zeros((self._ny, self._nx))
        delta[self._ny // 2, self._nx // 2] = 1.0
        self._filter_sigma = 2.0
        kernel = ndimage.gaussian_filter(delta, self._filter_sigma, mode="wrap")
        self._norm = float(np.sqrt((kernel**2).sum()))

    def log_error(self, frame: int) -> FloatArray:
        """X of a frame, (H, W) float64."""
        g = self.params.global_share
        smooth = ndimage.gaussian_filter(self._nodes[frame], self._filter_sigma, mode="wrap")
        smooth /= self._norm
        spatial = self._Ay @ smooth @ self._Ax.T
        return self.sigma * (math.sqrt(g) * self._global[frame] + math.sqrt(1.0 - g) * spatial)


def bleed_edges(
    depth: npt.NDArray[np.float32], bleed_px: int, edge_ratio: float
) -> npt.NDArray[np.float32]:
    """Mix foreground and background depth in a band of ``bleed_px`` around discontinuities.

    A pixel is on an edge when its 3x3 neighbourhood's largest valid depth exceeds
    ``edge_ratio`` times the smallest; band pixels take the mean valid depth of their
    ``(2 bleed_px + 1)``-square window (what a CNN's smooth output does at object borders).
    """
    if bleed_px <= 0:
        return depth
    valid = depth > 0
    big = np.where(valid, depth, np.inf)
    dmin = ndimage.minimum_filter(big, size=3)
    dmax = ndimage.maximum_filter(np.where(valid, depth, 0.0), size=3)
    edge = valid & (dmax > edge_ratio * dmin)
    if not edge.any():
        return depth
    size = 2 * bleed_px + 1
    band = ndimage.maximum_filter(edge, size=size) & valid
    num = ndimage.uniform_filter(np.where(valid, depth, 0.0).astype(np.float32), size=size)
    den = ndimage.uniform_filter(valid.astype(np.float32), size=size)
    out = depth.copy()
    out[band] = (num[band] / np.maximum(den[band], 1e-12)).astype(np.float32)
    return out


def degrade_depth(
    depth: npt.NDArray[np.float32], log_error: FloatArray | None, params: DepthNoise
) -> npt.NDArray[np.float32]:
    """Ground-truth depth -> predicted depth: edge bleeding, error field, max-depth cap."""
    valid = np.isfinite(depth) & (depth > 0)
    gt = np.where(valid, depth, 0.0).astype(np.float32)
    out = bleed_edges(gt, params.bleed_px, params.edge_ratio)
    if log_error is not None:
        out = (out * np.exp(log_error)).astype(np.float32)
    out[~valid] = 0.0
    out[out > params.max_depth] = 0.0
    return out.astype(np.float32)


# --------------------------------------------------------------------------- misses


def simulate_misses(
    rng: np.random.Generator, recall: FloatArray, params: MissNoise
) -> npt.NDArray[np.bool_]:
    """Missed flags of one track's consecutive frames given each frame's recall.

    Draws exactly three uniforms per frame whatever the outcome, so a track's flags depend
    on its own recalls and generator only.
    """
    n = recall.shape[0]
    u = rng.random((n, 3))
    missed = np.zeros(n, dtype=bool)
    mean_run = params.mean_run_length
    stay_short = 1.0 - 1.0 / params.short_run_mean
    stay_long = 1.0 - 1.0 / params.long_run_mean
    # start in the stationary state of the first frame's bucket
    state = 0  # 0 detected, 1 short miss, 2 long miss
    m0 = 1.0 - float(recall[0]) if n else 0.0
    if n and u[0, 0] < m0:
        state = 1 if u[0, 1] < params.short_run_share else 2
    for t in range(n):
        m = min(max(1.0 - float(recall[t]), 0.0), 1.0)
        if t > 0:
            if state == 0:
                p_enter = 1.0 if m >= 1.0 else min(m / ((1.0 - m) * mean_run), 1.0)
                if u[t, 0] < p_enter:
                    state = 1 if u[t, 1] < params.short_run_share else 2
            else:
                stay = stay_short if state == 1 else stay_long
                if m <= 0.0 or u[t, 2] >= stay:
                    state = 0
        missed[t] = state != 0
    return missed


def miss_runs(missed: npt.NDArray[np.bool_]) -> npt.NDArray[np.int64]:
    """Lengths of the runs of True in a boolean sequence."""
    padded = np.concatenate([[False], np.asarray(missed, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return np.asarray(edges[1::2] - edges[0::2], dtype=np.int64)


# --------------------------------------------------------------------------- tracks


@dataclass
class TrackNoise:
    """The noise of one track over every frame of the sequence (index = frame).

    Attributes:
        box2d: (N, 4) box edge errors as fractions of the box height (bias included;
            occlusion scale not yet applied).
        mask_px: (N,) int erosion (< 0) / dilation (> 0) in pixels.
        center: (N, 3) [ray, lateral x, lateral y] unit errors of the 3D centre.
        size: (N, 3) unit errors of h, w, l.
        yaw: (N,) unit yaw errors.
        flip: (N,) bool yaw flips.
        score_normal: (N,) standard normals of the scores (see :meth:`ScoreNoise.from_normal`).
        u_low: (N,) uniforms for the scores of low-score outputs.
        missed: (N,) bool (frames where the track is absent are False).
    """

    box2d: FloatArray
    mask_px: npt.NDArray[np.int64]
    center: FloatArray
    size: FloatArray
    yaw: FloatArray
    flip: npt.NDArray[np.bool_]
    score_normal: FloatArray
    u_low: FloatArray
    missed: npt.NDArray[np.bool_]


def make_track_noise(
    noise: OracleNoise,
    seed: int,
    track_id: int,
    n_frames: int,
    frames: npt.NDArray[np.int64],
    recall: FloatArray,
) -> TrackNoise:
    """Draw a track's noise; ``frames`` are its labelled frames, ``recall`` their recalls.

    The draws come in a fixed order from ``keyed_rng(seed, STREAM_TRACK, track_id + 1)``,
    each component from its own child generator, so switching one component off does not
    change the others.
    """
    base = np.random.SeedSequence([int(seed), STREAM_TRACK, int(track_id) + 1])
    r_box, r_mask, r_3d, r_score, r_miss = (np.random.default_rng(s) for s in base.spawn(5))
    n = n_frames
    box2d = np.zeros((n, 4))
    if noise.boxes2d is not None:
        p = noise.boxes2d
        z = ar1(r_box, n, p.rho, (4,))
        c = p.vertical_corr
        z[:, 3] = c * z[:, 1] + math.sqrt(max(1.0 - c * c, 0.0)) * z[:, 3]
        scale = math.exp(p.track_scale_sd * r_box.standard_normal() - p.track_scale_sd**2)
        box2d = np.asarray(p.bias) + scale * np.asarray(p.sigma) * z
    mask_px = np.zeros(n, dtype=np.int64)
    if noise.masks is not None:
        m = noise.masks
        raw = m.sd_px * ar1(r_mask, n, m.rho)
        mask_px = np.clip(np.rint(raw), -m.max_px, m.max_px).astype(np.int64)
    center = np.zeros((n, 3))
    size = np.zeros((n, 3))
    yaw = np.zeros(n)
    flip = np.zeros(n, dtype=bool)
    if noise.boxes3d is not None:
        b = noise.boxes3d
        center = ar1(r_3d, n, b.centre_rho, (3,))
        size = ar1(r_3d, n, b.size_rho, (3,))
        yaw = ar1(r_3d, n, b.yaw_rho)
        flip = r_3d.random(n) < b.flip_prob
    score_normal = r_score.standard_normal(n)
    u_low = r_score.random((n, 2))[:, 0]
    missed = np.zeros(n, dtype=bool)
    if noise.misses is not None and frames.size:
        order = np.argsort(frames, kind="stable")
        flags = simulate_misses(r_miss, recall[order], noise.misses)
        missed[frames[order]] = flags
    return TrackNoise(box2d, mask_px, center, size, yaw, flip, score_normal, u_low, missed)


def morph_mask(mask: npt.NDArray[np.bool_], offset_px: int) -> npt.NDArray[np.bool_]:
    """Dilate (offset > 0) or erode (offset < 0) a mask by ``|offset|`` pixels (4-connected)."""
    if offset_px == 0 or not mask.any():
        return mask
    k = abs(int(offset_px))
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    r0, r1 = max(rows[0] - k - 1, 0), min(rows[-1] + k + 2, h)
    c0, c1 = max(cols[0] - k - 1, 0), min(cols[-1] + k + 2, w)
    crop = mask[r0:r1, c0:c1]
    if offset_px > 0:
        crop = ndimage.binary_dilation(crop, iterations=k)
    else:
        crop = ndimage.binary_erosion(crop, iterations=k, border_value=1)
    out = np.zeros_like(mask)
    out[r0:r1, c0:c1] = crop
    return out
