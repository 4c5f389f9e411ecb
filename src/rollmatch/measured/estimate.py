r"""FRFs and metrics of measured runs, with their uncertainty.

**Swept sine** (``test="sweep"``). A swept sine is a transient, so each whole run is one
record, not a series of windowed Welch segments (those bias a 25 s sweep's 0.5 Hz yaw gain by
several per cent: each window sees another band). The FRF of each record is estimated by the
local polynomial method (LPM) [1]_: around every bin k of the record's DFT (rectangular
window, no padding) the output is modelled over the 2n + 1 bins k − n … k + n
(:data:`LPM_HALF_WIDTH`; shifted at the band's ends) as

    Y(k + r) = e^(−iωτ)·P(r)·X(k + r) + T₀(r) + Σ_g e^(−iω t_g)·T_g(r) + E(k + r),

with P, T polynomials in r (degrees :data:`LPM_ORDER`, :data:`LPM_TRANSIENT_ORDER`):

* T₀ is the transient of a record that does not start or end at rest;
* a gap of the log inside a record (a dropout up to :data:`BRIDGE_S`) is zero-filled, and
  what the zeros leave out is a short stretch of signal at time t_g, whose DFT is smooth in
  frequency once its position's phase e^(−iω t_g) is taken out: the term T_g (no sample is
  interpolated across the gap);
* τ is each output's delay, the slope of its phase from a first pass, so that P carries the
  curvature of the FRF and not its phase's trend (which a quadratic over ±n bins would bend);
* E is the noise, white over the window;
* the steer's own noise (its density in the straight-ahead start) would shrink H by
  |X|²/(|X|² + |N|²) (regression dilution): that factor is divided out (at most 10 %).

Least squares gives P(0) and, from the residual with q = 2n + 1 − #parameters complex degrees
of freedom, the noise covariance between the outputs and so the covariance of Ĥ. What the
polynomials do not fit and the sweep's nonlinear distortion (its harmonics fall on bins
where the input is elsewhere) count as noise: the intervals are wider than the noise alone
would make them, never narrower. Records are combined bin by bin on a common grid by their
inverse variances (the average over runs), each only where its input excites (its power at
least :data:`EXCITED` of the best record's); the coherence is γ² = 1/(1 + n_d·var(Ĥ)/|Ĥ|²)
(Bendat & Piersol's relation between the random error and γ² for n_d averages [2]_).

The six metrics follow :func:`rollmatch.manoeuvres.spectral.metrics_from_frf` (the same keys
and definitions); their 95 % intervals come from the estimate's covariance at the metric
frequency: the gains' |Ĥ| ± t·σ/√2, the delays' phases ± t·σ/(√2·|Ĥ|) (f6 with the
covariance between the yaw-rate and a_y estimates), t Student's for the combined degrees of
freedom. f4 is the fit's (its band and ``yaw_resonance_resolved`` as for a simulated sweep).

**Stepped sine** (``test="stepped"``, ISO 7401's continuous sinusoidal input): every
segment holding a steady sine is one run at one frequency (the peak of its steer's spectrum,
refined); over its last whole periods (at least the second half of the run) the first three
harmonics and a constant are fitted by least squares to the steer and every output
(:func:`harmonic_fit`), H = C_y/C_x of the first harmonics; its covariance is that of batch
means: the same fit in up to :data:`STEPPED_BLOCKS` blocks of whole periods, the scatter of
their H over the number of blocks (every error source the data carry; the steer's enters
every output, so they correlate), with Student's t of the blocks' degrees of freedom. The metrics come from
the run at the metric frequency (within :data:`AT_FREQUENCY`), else from the two runs around
it (gain and phase interpolated linearly); f4 is the vertex of the parabola through the
highest yaw-rate gain and its neighbours, its band those neighbours' frequencies.

**Step steer** (``test="step"``): every step of the steer in a log is one run (a rise to at
least half its largest value, held ≥ 2 s); the ISO 7401 values of each
(:func:`rollmatch.manoeuvres.step_steer.step_values`, time zero at 50 % of the steer, the
steady state the mean of the run's last second) and their mean, run-to-run standard
deviation and the 95 % interval of the mean.

References
----------
.. [1] Pintelon, R., Schoukens, J., Vandersteen, G., Barbé, K., Estimation of nonparametric
   noise and FRF models for multivariable systems — Part I: Theory, Mechanical Systems and
   Signal Processing 24 (2010) 573–595.
.. [2] Bendat, J. S., Piersol, A. G., Random Data, 4th ed., Wiley 2010, §9.2 (random errors of
   FRF estimates).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rollmatch.core.conditions import FREQUENCY_HZ
from rollmatch.core.errors import InputError
from rollmatch.core.results import OUTPUTS, FRFEstimate, _frf_frame

__all__ = ["MeasuredFRF", "Measurement", "measure", "lpm_frf", "LPM_ORDER", "LPM_HALF_WIDTH",
           "GRID_STEP_HZ", "BRIDGE_S", "TESTS", "harmonic_fit"]

#: degree R of the local polynomials of H and T [-]
LPM_ORDER = 2
#: half-width n of the local window [bins]
LPM_HALF_WIDTH = 12
#: degree of the local polynomial of the transient T [-]
LPM_TRANSIENT_ORDER = 2
#: spacing of the common frequency grid of the combined estimate [Hz]
GRID_STEP_HZ = 0.01
#: the longest gap inside one record [s]: segments closer than this are one record, the gap
#: zero-filled (its effect on the DFT is smooth in frequency: the LPM's transient term)
BRIDGE_S = 1.0
#: whether the estimate is corrected for the steer's own noise (its density in the
#: straight-ahead start)
INPUT_NOISE = True
#: whether the second pass takes each output's delay out before the local fit
DELAY_COMPENSATION = True
#: a record's input power, relative to the best record's at a frequency, below which it does
#: not count there [-]
EXCITED = 0.1
#: the tests a log may hold
TESTS = ("sweep", "stepped", "step")
#: the zero-phase low-pass under which a step run's peaks are found [Hz] (its response times
#: on the prepared data)
STEP_PEAK_HZ = 3.0
#: the most blocks of whole periods whose scatter gives a stepped-sine run's covariance [-]
STEPPED_BLOCKS = 8
#: a stepped-sine run's frequency within this fraction of the metric frequency is taken as
#: at it (else the two runs around it are interpolated) [-]
AT_FREQUENCY = 0.02

_CHANNEL_OF = {"yaw_rate": "yaw_rate", "roll": "roll_angle", "sideslip": "sideslip_angle",
               "lateral_acceleration": "lateral_acceleration"}


@dataclass(frozen=True)
class MeasuredFRF:
    """A measured FRF per rad of steering-wheel angle on a uniform grid, with its uncertainty.

    Attributes
    ----------
    frequency_hz : ndarray (F,)
        [Hz].
    yaw_rate, roll, sideslip, lateral_acceleration : ndarray (F,), complex
        The combined estimates (NaN where an output was not measured).
    sd : dict
        {output: ndarray (F,)} standard deviation of each complex estimate, √E|Ĥ − H|².
    cov : ndarray (F, 4, 4), complex
        Covariance between the outputs' estimates (order of
        :data:`rollmatch.core.results.OUTPUTS`).
    coherence : dict
        {output: ndarray (F,)} γ² [-].
    dof : ndarray (F,)
        Complex degrees of freedom of the noise estimate [-].
    bandwidth_hz : ndarray (F,)
        Width of the local windows there [Hz] (estimates closer than this share data: a fit to
        the FRF counts one independent point per bandwidth).
    records : int
        Records combined [-].
    """

    frequency_hz: np.ndarray
    yaw_rate: np.ndarray
    roll: np.ndarray
    sideslip: np.ndarray
    lateral_acceleration: np.ndarray
    sd: dict
    cov: np.ndarray
    coherence: dict
    dof: np.ndarray
    bandwidth_hz: np.ndarray = None
    records: int = 1

    def estimate(self) -> FRFEstimate:
        """As an :class:`~rollmatch.core.results.FRFEstimate` (for the metrics)."""
        return FRFEstimate(frequency_hz=self.frequency_hz, coherence=dict(self.coherence),
                           method="lpm", **{k: getattr(self, k) for k in OUTPUTS})

    def to_frame(self):
        """pandas DataFrame: ``frequency_hz``, each output's gain and phase (the columns of
        :meth:`rollmatch.FrequencyResponse.to_frame`), their standard deviations (``_sd``)
        and 95 % bounds (``_low``, ``_high``), the coherence, the grid step and the windows'
        ``bandwidth_hz``."""
        from scipy import stats

        df = _frf_frame(self.frequency_hz, {k: getattr(self, k) for k in OUTPUTS})
        t = stats.t.ppf(0.975, 2 * np.maximum(self.dof, 1))
        from rollmatch.core.results import _FRAME_COLUMNS

        for k, (col, scale) in _FRAME_COLUMNS.items():
            h = getattr(self, k)
            half = t * self.sd[k] / np.sqrt(2)
            g = np.abs(h)
            df[f"{col}_sd"] = self.sd[k] / np.sqrt(2) * scale
            df[f"{col}_low"] = (g - half) * scale
            df[f"{col}_high"] = (g + half) * scale
            stem = col.split("_gain")[0]
            with np.errstate(invalid="ignore", divide="ignore"):
                dph = np.rad2deg(np.arcsin(np.clip(half / g, 0, 1)))
                df[f"{stem}_phase_deg_sd"] = np.rad2deg(self.sd[k] / np.sqrt(2) / g)
            df[f"{stem}_phase_deg_low"] = df[f"{stem}_phase_deg"] - dph
            df[f"{stem}_phase_deg_high"] = df[f"{stem}_phase_deg"] + dph
            df[f"{stem}_coherence"] = self.coherence[k]
        df["grid_step_hz"] = np.gradient(self.frequency_hz)
        df["bandwidth_hz"] = self.bandwidth_hz if self.bandwidth_hz is not None else np.nan
        return df


@dataclass(frozen=True)
class Measurement:
    """What a set of measured logs says: the prepared logs, the FRF, the metrics with their
    95 % intervals (sweep) or the ISO 7401 values per run and their spread (step).

    Attributes
    ----------
    test : str
        ``"sweep"``, ``"stepped"`` or ``"step"``.
    logs : list of PreparedLog
        The logs as prepared (their steps and flags).
    values : dict
        {metric key: value} (the keys of ``rollmatch metrics --json`` or of the step test).
    intervals : dict
        {metric key: (low, high)} 95 % intervals (NaN where none).
    extra : dict
        Further values (f4's band and resolvability, the coherence at the metric frequency).
    frf : MeasuredFRF or None
        The sweep's FRF.
    runs : list of dict
        Per run: its log, start and end [s], and (step) its values.
    flags : list of str
        Everything that makes a number weak.
    frequency_hz : float
        Metric frequency [Hz].
    """

    test: str
    logs: list
    values: dict
    intervals: dict
    extra: dict = field(default_factory=dict)
    frf: MeasuredFRF | None = None
    runs: list = field(default_factory=list)
    flags: list = field(default_factory=list)
    frequency_hz: float = FREQUENCY_HZ

    def to_frame(self):
        """pandas DataFrame, one row per value: ``key``, ``value``, ``low``, ``high``."""
        import pandas as pd

        return pd.DataFrame({
            "key": list(self.values),
            "value": [self.values[k] for k in self.values],
            "low": [self.intervals.get(k, (np.nan, np.nan))[0] for k in self.values],
            "high": [self.intervals.get(k, (np.nan, np.nan))[1] for k in self.values],
        })

    def to_dict(self) -> dict:
        """JSON-ready: the values under their keys (as ``rollmatch metrics --json``), then
        ``ci95``, the extras, the runs, the logs' preparation and the flags."""
        def num(x):
            x = float(x)
            return x if np.isfinite(x) else None

        out = {k: num(v) for k, v in self.values.items()}
        out.update({k: (v if isinstance(v, bool | str) else num(v))
                    for k, v in self.extra.items()})
        out["test"] = self.test
        out["model"] = "measured"
        if self.test in ("sweep", "stepped"):
            out["frequency_hz"] = self.frequency_hz
        out["ci95"] = {k: [num(a), num(b)] for k, (a, b) in self.intervals.items()}
        out["runs"] = self.runs
        out["logs"] = [lg.to_dict() for lg in self.logs]
        out["flags"] = list(self.flags)
        return out


def lpm_frf(x, ys, rate_hz, f_max, order=None, half_width=None, transient_order=None,
            delays=None, breaks=(), input_noise=0.0):
    """The local polynomial FRF estimate of one record (module docstring).

    Parameters
    ----------
    x : ndarray (T,)
        Input (steering-wheel angle) [rad].
    ys : ndarray (M, T)
        Outputs (SI).
    rate_hz : float
        Sampling rate [Hz].
    f_max : float
        Highest centre frequency kept [Hz].
    order, half_width, transient_order : int, optional
        R, n and the transient's degree [-] (default :data:`LPM_ORDER`,
        :data:`LPM_HALF_WIDTH`, :data:`LPM_TRANSIENT_ORDER`).
    breaks : sequence of float
        Times [s] from the record's start of gaps inside it (zero-filled): each adds a
        transient e^(−iωt)·T_t(r), the DFT of what happened at t being smooth in frequency
        once its position's phase is taken out.
    input_noise : float
        One-sided noise density of the input [rad²/Hz]: least squares with a noisy
        regressor shrinks H by |X|²/(|X|² + |N|²) (regression dilution); the estimate and its
        covariance are divided by that factor (at most 10 % undone), from the window's |X|²
        and E|N|² = S·N·rate/2 per bin.
    delays : ndarray (M,), optional
        Delays τ [s] taken out of each output first (H = e^(−iωτ)·P with P the local
        polynomial: the phase's trend left to the exponential, the curvature to P).

    Returns
    -------
    f : ndarray (K,)
        Centre frequencies [Hz] (bins 1 … up to f_max; the windows at the ends shifted).
    theta : ndarray (K, P, M)
        Local coefficients: P's R + 1 then T's, per output (r scaled to r/n).
    ginv : ndarray (K, P, P)
        (KᴴK)⁻¹ of each window.
    s2 : ndarray (K, M, M)
        Noise covariance between the outputs' DFTs [per bin].
    q : int
        Complex degrees of freedom [-].
    df : float
        Bin spacing [Hz].
    power : ndarray (K,)
        Mean |X|² over each window (the input's excitation there).
    """
    order = LPM_ORDER if order is None else order
    half_width = LPM_HALF_WIDTH if half_width is None else half_width
    rt = LPM_TRANSIENT_ORDER if transient_order is None else transient_order
    n_t = x.size
    X = np.fft.rfft(x)
    Y = np.fft.rfft(ys, axis=-1)
    df = rate_hz / n_t
    if delays is not None:
        Y = Y * np.exp(2j * np.pi * np.arange(X.size) * df * np.asarray(delays)[:, None])
    n = half_width
    top = min(int(np.floor(f_max / df)), X.size - 1)
    centres = np.arange(1, top + 1)
    npar = order + 1 + (rt + 1) * (1 + len(breaks))
    q = 2 * n + 1 - npar
    if centres.size == 0 or q < 1 or X.size < 2 * n + 2:
        return (np.zeros(0), np.zeros((0, npar, ys.shape[0]), complex),
                np.zeros((0, npar, npar), complex),
                np.zeros((0, ys.shape[0], ys.shape[0]), complex), q, df, np.zeros(0))
    # windows of 2n + 1 bins around each centre, shifted at the ends to stay within bins
    # 1 … (the DC bin is left out: the offsets removed, it carries no information)
    first = np.clip(centres - n, 1, X.size - 2 * n - 1)
    idx = first[:, None] + np.arange(2 * n + 1)[None, :]  # (K, W)
    r = (idx - centres[:, None]) / n  # offsets from the centre, scaled
    rs = r[..., None] ** np.arange(max(order, rt) + 1)  # (K, W, ·)
    Xw = X[idx]  # (K, W)
    cols = [Xw[..., None] * rs[..., : order + 1], rs[..., : rt + 1].astype(complex)]
    for tb in breaks:
        rot = np.exp(-2j * np.pi * idx * df * tb)  # (K, W)
        cols.append(rot[..., None] * rs[..., : rt + 1])
    Kmat = np.concatenate(cols, axis=-1)  # (K, W, P)
    Yw = np.moveaxis(Y[:, idx], 0, -1)  # (K, W, M)
    # least squares by QR (the columns differ in scale by |X|)
    Q, Rm = np.linalg.qr(Kmat)
    theta = np.linalg.solve(Rm, np.conj(np.swapaxes(Q, -1, -2)) @ Yw)
    E = Yw - Kmat @ theta
    s2 = np.einsum("kwi,kwj->kij", np.conj(E), E) / q
    Rinv = np.linalg.inv(Rm)
    ginv = Rinv @ np.conj(np.swapaxes(Rinv, -1, -2))
    power = np.mean(np.abs(Xw) ** 2, axis=1)
    if input_noise > 0:
        nn = input_noise * n_t * rate_hz / 2.0  # E|N_k|² of the input's noise
        lam = np.clip(1.0 - nn / power, 0.9, 1.0)  # the dilution, at most 10 % undone
        theta[:, : order + 1, :] /= lam[:, None, None]
        ginv[:, : order + 1, : order + 1] /= (lam**2)[:, None, None]
    return centres * df, theta, ginv, s2, q, df, power


def _on_grid(grid, f, theta, ginv, s2, df, order, half_width, delays=None):
    """H, its covariance between outputs, and |X|²-weighted info of one record evaluated on
    ``grid`` from the nearest window's local polynomial."""
    k = np.clip(np.rint((grid - f[0]) / df).astype(int), 0, f.size - 1)
    rr = (grid - f[k]) / (df * half_width)  # offset in r/n
    v = rr[:, None] ** np.arange(order + 1)[None, :]  # (G, R+1)
    th = theta[k][:, : order + 1, :]  # (G, R+1, M)
    H = np.einsum("gp,gpm->gm", v, th)
    gH = ginv[k][:, : order + 1, : order + 1]
    w = np.einsum("gp,gpq,gq->g", v, gH, np.conj(v)).real  # v (KᴴK)⁻¹ vᴴ
    cov = w[:, None, None] * s2[k]  # (G, M, M): E[ε_i* ε_j]
    inside = np.abs(grid - f[k]) <= 0.5 * df + 1e-12
    if delays is not None:  # H = e^(−iωτ)·P; cov[i, j] = E[ε_i* ε_j]
        rot = np.exp(-2j * np.pi * grid[:, None] * np.asarray(delays)[None, :])
        H = H * rot
        cov = np.conj(rot)[:, :, None] * cov * rot[:, None, :]
    return H, cov, inside


def _records(lg):
    """The records of a prepared log: its segments joined where they are at most
    :data:`BRIDGE_S` apart, the gaps zero-filled: (start, end, log, steer, channels, the
    time zero-filled, the gaps' times from the start)."""
    groups, cur = [], [lg.segments[0]]
    for s in lg.segments[1:]:
        if s.time[0] - cur[-1].time[-1] <= BRIDGE_S:
            cur.append(s)
        else:
            groups.append(cur)
            cur = [s]
    groups.append(cur)
    out = []
    for g in groups:
        t0, t1 = g[0].time[0], g[-1].time[-1]
        n = int(round((t1 - t0) * lg.rate_hz)) + 1
        chans = {k: np.zeros(n) for k in g[0].channels}
        filled = n
        breaks = [0.5 * (a.time[-1] + b.time[0]) - t0 for a, b in zip(g[:-1], g[1:], strict=True)]
        for s in g:
            i0 = int(round((s.time[0] - t0) * lg.rate_hz))
            m = min(s.time.size, n - i0)
            for k in chans:
                chans[k][i0:i0 + m] = s.channels[k][:m]
            filled -= m
        out.append((t0, t1, lg, chans["steering_wheel_angle"], chans,
                    max(filled, 0) / lg.rate_hz, breaks))
    return out


def _combine(records, have, grid, f_low, f_high, delays=None):
    """The records' LPM estimates combined on ``grid`` (module docstring): H, its covariance,
    the degrees of freedom, the records used, and the runs' table."""
    M = len(OUTPUTS)
    num = np.zeros((grid.size, M), complex)
    cov_sum = np.zeros((grid.size, M, M), complex)
    wsum = np.zeros((grid.size, M))
    dof = np.zeros(grid.size)
    runs, per = [], []
    band = np.full(grid.size, np.inf)
    for t0_, t1_, lg, x, chans, gap, breaks in records:
        ys = np.stack([chans[_CHANNEL_OF[k]] if have[k] else np.zeros_like(x)
                       for k in OUTPUTS])
        f, theta, ginv, s2, q, df, power = lpm_frf(
            x, ys, lg.rate_hz, f_high + 0.5, delays=delays, breaks=breaks,
            input_noise=lg.noise_density.get("steering_wheel_angle", 0.0) if INPUT_NOISE
            else 0.0)
        runs.append({"log": lg.source, "start_s": float(t0_), "end_s": float(t1_),
                     "zero_filled_s": float(gap)})
        if f.size == 0 or f[0] > f_low:
            continue
        H, cov, inside = _on_grid(grid, f, theta, ginv, s2, df, LPM_ORDER, LPM_HALF_WIDTH,
                                  delays)
        # the input's power per unit time there: records compare at equal footing
        pw = np.interp(grid, f, power) * df / lg.rate_hz ** 2
        per.append((H, cov, inside, q, pw, (2 * LPM_HALF_WIDTH + 1) * df))
    # a record counts where it excites: its input power at least EXCITED of the best one's
    # (elsewhere its estimate is its transient's, with a variance the LPM underrates)
    best = np.max([p[4] for p in per], axis=0) if per else np.zeros(grid.size)
    used = 0
    for H, cov, inside, q, pw, width in per:
        use = inside & (pw >= EXCITED * best)
        if not use.any():
            continue
        used += 1
        var = np.real(np.diagonal(cov, axis1=1, axis2=2))  # (G, M)
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(use[:, None] & (var > 0), 1.0 / var, 0.0)
        num += w * H
        wsum += w
        # the combined covariance: Σ w_i w_j cov / (Σw_i Σw_j)
        cov_sum += w[:, :, None] * w[:, None, :] * cov
        dof += np.where(use, q, 0)
        band = np.where(use, np.minimum(band, width), band)
    with np.errstate(divide="ignore", invalid="ignore"):
        Hc = num / wsum
        cov = cov_sum / (wsum[:, :, None] * wsum[:, None, :])
    for j, k in enumerate(OUTPUTS):
        if not have[k]:
            Hc[:, j] = np.nan
    return Hc, cov, dof, used, runs, band


def _delays(grid, Hc, cov, f_low, f_top=2.0):
    """Each output's delay [s]: the weighted slope of its unwrapped phase over
    f_low … f_top (0 where not measured)."""
    sel = (grid >= f_low) & (grid <= f_top)
    out = np.zeros(Hc.shape[1])
    w = 2 * np.pi * grid[sel]
    for j in range(Hc.shape[1]):
        h = Hc[sel, j]
        if not np.all(np.isfinite(h)):
            continue
        ph = np.unwrap(np.angle(h))
        wt = np.abs(h) ** 2 / np.maximum(np.real(cov[sel, j, j]), 1e-300)
        A = np.stack([np.ones_like(w), w], 1) * np.sqrt(wt)[:, None]
        c = np.linalg.lstsq(A, ph * np.sqrt(wt), rcond=None)[0]
        out[j] = -c[1]
    return out


def _metric_intervals(values, Hf, Cf, t, frequency_hz):
    """The 95 % intervals of the five metrics read off one complex response: the gains'
    |Ĥ| ± t·σ/√2, the delays' phases ± t·σ/(√2·|Ĥ|)/ω (f6 with the covariance between the
    yaw-rate and a_y estimates). ``Hf`` (4,) and ``Cf`` (4, 4) (E[ε_i* ε_j]) in the order of
    :data:`OUTPUTS`; NaN values give NaN intervals."""
    ix = {k: i for i, k in enumerate(OUTPUTS)}
    out = {}
    for key, name in (("yaw_rate_gain", "yaw_rate"), ("roll_gain", "roll"),
                      ("sideslip_gain", "sideslip")):
        half = t * np.sqrt(np.real(Cf[ix[name], ix[name]]) / 2)
        out[key] = (values[key] - half, values[key] + half)
    ir, ia = ix["yaw_rate"], ix["lateral_acceleration"]
    hr, ha = Hf[ir], Hf[ia]
    var_pa = np.real(Cf[ia, ia]) / (2 * abs(ha) ** 2)
    var_pr = np.real(Cf[ir, ir]) / (2 * abs(hr) ** 2)
    # Cov(Im(ε_r/H_r), Im(ε_a/H_a)) = Re(E[ε_r ε_a*]/(H_r H_a*))/2; Cf[i, j] = E[ε_i* ε_j]
    c_ra = np.real(np.conj(Cf[ir, ia]) / (hr * np.conj(ha))) / 2
    w = 2 * np.pi * frequency_hz
    for key, var in (("ay_delay_s", var_pa),
                     ("yaw_ay_delay_s", max(var_pr + var_pa - 2 * c_ra, 0.0))):
        half = t * np.sqrt(var) / w
        out[key] = (values[key] - half, values[key] + half)
    return out


def _sweep(logs, frequency_hz, f_low, f_high):
    from scipy import stats

    from rollmatch.manoeuvres.spectral import metrics_from_frf

    grid = np.round(np.arange(f_low, f_high + 1e-9, GRID_STEP_HZ), 10)
    flags = []
    have = {k: all(_CHANNEL_OF[k] in s.channels for lg in logs for s in lg.segments)
            for k in OUTPUTS}
    records = [rec for lg in logs for rec in _records(lg)]
    longest = max(rec[1] - rec[0] for rec in records)
    need = 2.0 / f_low
    if longest < need:
        lg = logs[0]
        raise InputError(f"{lg.source}: time", float(round(longest, 2)),
                         f"the longest run is too short for the lowest frequency {f_low:g} Hz "
                         f"(needs ≥ {need:.1f} s: two of its periods)")
    Hc, cov, dof, used, runs, band = _combine(records, have, grid, f_low, f_high)
    if used == 0:
        raise InputError(f"{logs[0].source}: time", float(round(longest, 2)),
                         f"no run covers {f_low:g} Hz")
    if DELAY_COMPENSATION:  # again with each output's delay taken out (P flatter in phase)
        tau = _delays(grid, Hc, cov, f_low, min(2.0, f_high))
        Hc, cov, dof, used, runs, band = _combine(records, have, grid, f_low, f_high, tau)
    sd = {k: np.sqrt(np.real(cov[:, j, j])) for j, k in enumerate(OUTPUTS)}
    coh = {}
    for k in OUTPUTS:
        # γ² from the estimate's relative variance: var(Ĥ)/|H|² = (1 − γ²)/(γ²·n_d) [2]_
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = sd[k] ** 2 / np.abs(Hc[:, OUTPUTS.index(k)]) ** 2
        coh[k] = np.where(np.isfinite(rel), 1.0 / (1.0 + rel * np.maximum(dof, 1)), np.nan)
    frf = MeasuredFRF(frequency_hz=grid, sd=sd, cov=cov, coherence=coh, dof=dof,
                      bandwidth_hz=np.where(np.isfinite(band), band, np.nan), records=used, **{k: Hc[:, j] for j, k in enumerate(OUTPUTS)})
    met = metrics_from_frf(frf.estimate(), frequency_hz, f_low=f_low, f_high=f_high,
                           model="measured").to_dict()
    # intervals at the metric frequency, from the covariance interpolated there
    j = int(np.clip(np.searchsorted(grid, frequency_hz) - 1, 0, grid.size - 2))
    a = (frequency_hz - grid[j]) / (grid[j + 1] - grid[j])
    Hf = (1 - a) * np.stack([getattr(frf, k)[j] for k in OUTPUTS]) + a * np.stack(
        [getattr(frf, k)[j + 1] for k in OUTPUTS])
    Cf = (1 - a) * cov[j] + a * cov[j + 1]
    t = float(stats.t.ppf(0.975, 2 * max(min(dof[j], dof[j + 1]), 1)))
    values = {k: (np.nan if met[k] is None else met[k]) for k in
              ("yaw_rate_gain", "roll_gain", "sideslip_gain", "yaw_resonance_hz",
               "ay_delay_s", "yaw_ay_delay_s")}
    intervals = _metric_intervals(values, Hf, Cf, t, frequency_hz)
    intervals["yaw_resonance_hz"] = (met["yaw_resonance_low_hz"], met["yaw_resonance_high_hz"])
    extra = {"status": met["status"],
             "yaw_resonance_resolved": bool(met["yaw_resonance_resolved"]),
             "yaw_resonance_low_hz": met["yaw_resonance_low_hz"],
             "yaw_resonance_high_hz": met["yaw_resonance_high_hz"],
             "frf_ripple": met["frf_ripple"],
             "coherence_yaw_rate": float(np.interp(frequency_hz, grid, coh["yaw_rate"])),
             "records": used}
    if extra["coherence_yaw_rate"] < 0.8:
        flags.append(f"yaw_rate_gain: weak, the coherence at {frequency_hz:g} Hz is "
                     f"{extra['coherence_yaw_rate']:.2f} (the steer explains little of the "
                     "yaw rate there)")
    if met["yaw_resonance_hz"] is None:
        flags.append("yaw_resonance_hz: the fitted yaw-rate gain has no interior peak")
    elif not extra["yaw_resonance_resolved"]:
        flags.append(f"yaw_resonance_hz: not resolved (band {met['yaw_resonance_low_hz']:.3f}"
                     f"–{met['yaw_resonance_high_hz']:.3f} Hz)")
    for k in OUTPUTS:
        if not have[k]:
            flags.append(f"{_CHANNEL_OF[k]}: not measured, its metric is missing")
    for key in ("roll_gain", "sideslip_gain"):
        if not have["roll" if key == "roll_gain" else "sideslip"]:
            values[key] = np.nan
            intervals[key] = (np.nan, np.nan)
    return values, intervals, extra, frf, runs, flags


def harmonic_fit(t, ys, f_hz, harmonics=3):
    """Least-squares fit of a constant and ``harmonics`` harmonics of ``f_hz`` to each row.

    Parameters
    ----------
    t : ndarray (T,)
        Times [s].
    ys : ndarray (M, T)
        Signals.
    f_hz : float
        Fundamental [Hz].
    harmonics : int
        Harmonics fitted [-].

    Returns
    -------
    c1 : ndarray (M,), complex
        First harmonics' complex amplitudes (y ≈ Re(c1·e^(iωt))); their uncertainty comes
        from batch means of such fits (:func:`_stepped`).
    """
    w = 2 * np.pi * f_hz * (t - t[0])
    cols = [np.ones_like(t)]
    for h in range(1, harmonics + 1):
        cols += [np.cos(h * w), np.sin(h * w)]
    A = np.stack(cols, 1)
    coef, *_ = np.linalg.lstsq(A, ys.T, rcond=None)
    return coef[1] - 1j * coef[2]  # referred to t[0]: the phase every row shares


def _run_frequency(t, x):
    """A steady sine's frequency [Hz]: the peak of the zero-padded spectrum, refined by a
    parabola through the log-magnitudes."""
    n = 1 << int(np.ceil(np.log2(8 * x.size)))
    X = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size), n))
    k = int(np.argmax(X[1:])) + 1
    if 1 <= k < X.size - 1:
        a, b, c = np.log(X[k - 1:k + 2] + 1e-300)
        k = k + 0.5 * (a - c) / (a - 2 * b + c)
    return k / n / (t[1] - t[0])


def _stepped(logs, frequency_hz):
    from scipy import stats

    from rollmatch.manoeuvres.spectral import RESOLVED_BAND
    from rollmatch.metrics.handling import six_metrics

    have = {k: all(_CHANNEL_OF[k] in s.channels for lg in logs for s in lg.segments)
            for k in OUTPUTS}
    pts, runs, flags = [], [], []
    for lg in logs:
        for s in lg.segments:
            x = s.channels["steering_wheel_angle"]
            if np.max(np.abs(x)) <= 0 or s.duration_s < 3.0:
                continue
            f = _run_frequency(s.time[s.time.size // 2:], x[x.size // 2:])
            where = f"{lg.source}: run at {s.time[0]:.1f}–{s.time[-1]:.1f} s ({f:.3g} Hz)"
            # the steady stretch: the last periods whose steer amplitude is within 5 % of the
            # run's largest; its second half is fitted (the car settles in the first)
            per = int(round(lg.rate_hz / f))
            n_all = x.size // per
            if n_all < 4:
                flags.append(f"{where}: fewer than 4 periods, left out")
                continue
            amp = np.array([abs(harmonic_fit(s.time[x.size - (p + 1) * per:x.size - p * per],
                                             x[None, x.size - (p + 1) * per:x.size - p * per],
                                             f, harmonics=1)[0]) for p in range(n_all)])
            steady = amp >= 0.95 * amp.max()
            n_st = int(np.argmin(steady)) if not steady.all() else n_all  # from the end
            n_per = n_st // 2
            if n_per < 2:
                flags.append(f"{where}: no steady stretch of 4 periods at the end (the steer's "
                             "amplitude moves by more than 5 %), left out")
                continue
            m = n_per * per
            t = s.time[x.size - m:]
            ys = np.stack([x[-m:]] + [s.channels[_CHANNEL_OF[k]][-m:] if have[k]
                                       else np.zeros(m) for k in OUTPUTS])
            c = harmonic_fit(t, ys, f)
            fit_share = abs(c[0]) ** 2 / 2 / max(np.var(x[-m:]), 1e-300)
            if fit_share < 0.9:
                flags.append(f"{where}: its fundamental holds only {fit_share:.0%} of the "
                             "steer's variance (not a sine), left out")
                continue
            H = c[1:] / c[0]
            # the covariance from batch means: H of each block of whole periods, their scatter
            # (every error source the data carry, the steer's shared by all outputs)
            nb = min(n_per, STEPPED_BLOCKS)
            mb = (n_per // nb) * per
            Hb = []
            for b in range(nb):
                sl = slice(max(m - (b + 1) * mb, 0), m - b * mb)
                cb = harmonic_fit(t[sl], ys[:, sl], f)
                Hb.append(cb[1:] / cb[0])
            d = np.array(Hb) - np.mean(Hb, axis=0)
            cov = np.einsum("bi,bj->ij", np.conj(d), d) / (nb - 1) / nb
            pts.append((f, H, cov, nb - 1))
            runs.append({"log": lg.source, "start_s": float(s.time[0]),
                         "end_s": float(s.time[-1]), "frequency_hz": float(f),
                         "periods": n_per, "speed_kmh": s.speed_kmh})
    if not pts:
        raise InputError(f"{logs[0].source}: steering_wheel_angle", "no sine",
                         "no stepped-sine run found (a steady sine of at least 3 s)")
    pts.sort(key=lambda p: p[0])
    # runs at one frequency (within 1 %) pooled by their inverse variances
    pooled = []
    for p_ in pts:
        if pooled and p_[0] <= 1.01 * pooled[-1][-1][0]:
            pooled[-1].append(p_)
        else:
            pooled.append([p_])
    merged = []
    for grp in pooled:
        if len(grp) == 1:
            merged.append(grp[0])
            continue
        w = np.array([1.0 / np.maximum(np.real(np.diagonal(g[2])), 1e-300) for g in grp])
        W = w.sum(0)
        Hm = sum(wi * g[1] for wi, g in zip(w, grp, strict=True)) / W
        Cm = sum(np.outer(wi, wi) * g[2] for wi, g in zip(w, grp, strict=True)) / np.outer(W, W)
        fm = float(np.mean([g[0] for g in grp]))
        merged.append((fm, Hm, Cm, sum(g[3] for g in grp)))
        flags.append(f"{len(grp)} runs at {fm:.3g} Hz pooled")
    pts = merged
    fr = np.array([p[0] for p in pts])
    Hs = np.array([p[1] for p in pts])  # (P, 4)
    covs = np.array([p[2] for p in pts])
    dofs = np.array([p[3] for p in pts])
    j = int(np.argmin(np.abs(fr - frequency_hz)))
    if abs(fr[j] - frequency_hz) <= AT_FREQUENCY * frequency_hz:
        Hf, Cf, dof, a_w = Hs[j], covs[j], dofs[j], None
    else:
        below = np.flatnonzero(fr < frequency_hz)
        above = np.flatnonzero(fr > frequency_hz)
        if not (below.size and above.size):
            raise InputError(f"{logs[0].source}: frequency_hz", frequency_hz,
                             f"no run at or around it (runs at {np.round(fr, 3).tolist()} Hz)")
        i0, i1 = below[-1], above[0]
        a_w = (frequency_hz - fr[i0]) / (fr[i1] - fr[i0])
        g = (1 - a_w) * np.abs(Hs[i0]) + a_w * np.abs(Hs[i1])
        ph0, ph1 = np.angle(Hs[i0]), np.angle(Hs[i1])
        ph1 = ph0 + np.angle(np.exp(1j * (ph1 - ph0)))
        Hf = g * np.exp(1j * ((1 - a_w) * ph0 + a_w * ph1))
        Cf = (1 - a_w) ** 2 * covs[i0] + a_w**2 * covs[i1]
        dof = min(dofs[i0], dofs[i1])
        flags.append(f"metrics at {frequency_hz:g} Hz interpolated between the runs at "
                     f"{fr[i0]:.3g} and {fr[i1]:.3g} Hz: their intervals leave out the "
                     "interpolation's own error")
    t = float(stats.t.ppf(0.975, max(2 * dof, 1)))
    ix = {k: i for i, k in enumerate(OUTPUTS)}
    gains = {k: abs(Hf[ix[k]]) for k in OUTPUTS}
    ph_a = float(np.angle(Hf[ix["lateral_acceleration"]]))
    ph_r = float(np.angle(Hf[ix["yaw_rate"]]))
    # f4: the parabola's vertex through the highest yaw-rate gain and its neighbours
    gr = np.abs(Hs[:, ix["yaw_rate"]])
    k = int(np.argmax(gr))
    f4, lo4, hi4 = np.nan, np.nan, np.nan
    if 0 < k < fr.size - 1:
        xa, xb, xc = fr[k - 1:k + 2]
        ya, yb, yc = gr[k - 1:k + 2]
        den = (xa - xb) * (xa - xc) * (xb - xc)
        A = (xc * (yb - ya) + xb * (ya - yc) + xa * (yc - yb)) / den
        B = (xc**2 * (ya - yb) + xb**2 * (yc - ya) + xa**2 * (yb - yc)) / den
        f4 = float(np.clip(-B / (2 * A), xa, xc)) if A < 0 else float(xb)
        lo4, hi4 = float(xa), float(xc)
    vals = six_metrics(frequency_hz, gains, ph_a, ph_r, f4)
    values = {kk: float(v) for kk, v in vals.items()}
    intervals = _metric_intervals(values, Hf, Cf, t, frequency_hz)
    for key, out in (("roll_gain", "roll"), ("sideslip_gain", "sideslip")):
        if not have[out]:
            values[key] = np.nan
            intervals[key] = (np.nan, np.nan)
    intervals["yaw_resonance_hz"] = (lo4, hi4)
    resolved = bool(np.isfinite(f4) and hi4 - lo4 <= RESOLVED_BAND * f4)
    if not np.isfinite(f4):
        flags.append("yaw_resonance_hz: the runs' yaw-rate gain has no interior peak")
    elif not resolved:
        flags.append(f"yaw_resonance_hz: not resolved (runs at {lo4:.3g}–{hi4:.3g} Hz around "
                     "the peak; add frequencies near it)")
    sd = np.sqrt(np.real(np.diagonal(covs, axis1=1, axis2=2)))
    with np.errstate(divide="ignore", invalid="ignore"):
        coh = {k: 1.0 / (1.0 + sd[:, i] ** 2 / np.abs(Hs[:, i]) ** 2) for k, i in ix.items()}
    frf = MeasuredFRF(frequency_hz=fr, sd={k: sd[:, i] for k, i in ix.items()}, cov=covs,
                      coherence=coh, dof=dofs, bandwidth_hz=np.full(fr.size, np.nan),
                      records=len(pts), **{k: Hs[:, i] for k, i in ix.items()})
    extra = {"status": "ok" if np.isfinite(f4) else "no-peak",
             "yaw_resonance_resolved": resolved, "yaw_resonance_low_hz": lo4,
             "yaw_resonance_high_hz": hi4, "records": len(pts)}
    return values, intervals, extra, frf, runs, flags


def _step(logs, lead_s=1.0, settle_s=1.0):
    from scipy import signal, stats

    from rollmatch.manoeuvres.step_steer import _assemble, _cubic, step_values

    recs = []
    for lg in logs:
        for s in lg.segments:
            d = s.channels["steering_wheel_angle"]
            big = np.max(np.abs(d))
            if big <= 0:
                continue
            on = np.abs(d) >= 0.5 * big
            edges = np.flatnonzero(np.diff(on.astype(int)) != 0) + 1
            starts = ([0] if on[0] else []) + [e for e in edges if on[e]]
            for st in starts:
                nxt = [e for e in edges if e > st and not on[e]]
                end = nxt[0] if nxt else d.size
                tt = s.time
                if tt[min(end, d.size - 1)] - tt[st] < settle_s + 1.0 or st == 0:
                    continue
                plateau = np.median(d[st + (end - st) // 2: end])
                # the hold ends where the steer leaves 5 % of its plateau (before a release)
                held = np.flatnonzero(np.abs(d[st:end] - plateau) <= 0.05 * abs(plateau))
                end = st + int(held[-1]) + 1 if held.size else end
                # time zero: 50 % of the steering input, by interpolation
                i = st
                t50 = tt[i - 1] + (0.5 * plateau - d[i - 1]) / (d[i] - d[i - 1]) * (
                    tt[i] - tt[i - 1])
                recs.append((lg, s, t50, st, end, plateau))
    if not recs:
        raise InputError(f"{logs[0].source}: steering_wheel_angle", "no step",
                         "no step of the steer found (a rise to a plateau held ≥ 2 s)")
    flags = []
    signs = np.sign([r[5] for r in recs])
    if (signs > 0).any() and (signs < 0).any():
        flags.append(f"steps in both directions ({int((signs > 0).sum())} left, "
                     f"{int((signs < 0).sum())} right): each taken as a left turn (the right "
                     "ones' signs flipped)")
    runs = []
    dt = 1.0 / logs[0].rate_hz
    length = min(s.time[min(end, s.time.size - 1)] - t50 for _, s, t50, _, end, _ in recs)
    grid = np.arange(-lead_s, length, dt)
    rows = {k: [] for k in ("yaw_rate", "lateral_acceleration", "roll_angle",
                            "sideslip_angle")}
    amps = []
    for (lg, s, t50, st, end, plateau), sg in zip(recs, signs, strict=True):
        for k in rows:
            if k in s.channels:
                rows[k].append(sg * np.interp(grid + t50, s.time, s.channels[k]))
            else:
                rows[k].append(np.full(grid.size, np.nan))
        amps.append(abs(plateau))
        runs.append({"log": lg.source, "t50_s": float(t50), "start_s": float(s.time[st]),
                     "end_s": float(s.time[min(end, s.time.size - 1)]),
                     "direction": "left" if sg > 0 else "right"})
    amp = np.array(amps)
    rec = {k: np.array(v) for k, v in rows.items()}
    last = grid >= grid[-1] - settle_s
    ss = {"yaw_rate": rec["yaw_rate"][:, last].mean(1),
          "lateral_acceleration": rec["lateral_acceleration"][:, last].mean(1),
          "roll": rec["roll_angle"][:, last].mean(1),
          "sideslip": rec["sideslip_angle"][:, last].mean(1)}
    names = {"yaw_rate": "yaw_rate", "lateral_acceleration": "lateral_acceleration",
             "roll": "roll_angle"}
    # the peaks on the responses smoothed (zero phase, STEP_PEAK_HZ): the maximum of noisy
    # samples sits above the response's by the noise
    sos = signal.butter(2, min(STEP_PEAK_HZ, 0.4 / dt), fs=1.0 / dt, output="sos")
    smooth = {c: signal.sosfiltfilt(sos, rec[c], axis=1) if rec[c].shape[1] > 12 else rec[c]
              for c in names.values()}
    notes = {}
    with np.errstate(all="ignore"):
        ev = {}
        for k, c in names.items():
            fast = step_values(grid, rec[c], ss[k], _cubic(grid, rec[c]), 0.0)
            slow = step_values(grid, smooth[c], ss[k], _cubic(grid, smooth[c]), 0.0)
            ev[k] = {"response_time_s": fast["response_time_s"],
                     "peak_time_s": slow["peak_time_s"], "overshoot_pct": slow["overshoot_pct"]}
        vals = _assemble(amp, ss, ev, notes)
        # the smoothed noise about the steady state, relative to it [%]
        noise = {k: 100 * np.std(smooth[c][:, last] - smooth[c][:, last].mean(1, keepdims=True),
                                 axis=1) / np.abs(ss[k]) for k, c in names.items()}
    values, intervals, spread = {}, {}, {}
    for k, v in vals.items():
        v = np.asarray(v, dtype=float)
        ok = np.isfinite(v)
        m = float(np.mean(v[ok])) if ok.any() else np.nan
        n = int(ok.sum())
        sd = float(np.std(v[ok], ddof=1)) if n > 1 else np.nan
        half = float(stats.t.ppf(0.975, n - 1) * sd / np.sqrt(n)) if n > 1 else np.nan
        values[k] = m
        intervals[k] = (m - half, m + half)
        spread[k] = sd
        for i, r in enumerate(runs):
            r[k] = float(v[i]) if np.isfinite(v[i]) else None
    extra = {"runs_n": len(runs)}
    flags += [f"{k}: {msg}" for k, arr in notes.items() for msg in sorted(set(arr)) if msg]
    for k, out in (("yaw_rate", "yaw_rate"), ("lateral_acceleration", "lateral_acceleration"),
                   ("roll", "roll")):
        key = f"step_{out}_overshoot_pct"
        if key not in values or not np.isfinite(values[key]):
            continue
        floor = 3.0 * float(np.nanmean(noise[k]))
        if values[key] < floor:
            what = (f"step_{out}_peak_time_s and its overshoot" if out != "roll"
                    else "step_roll_overshoot_pct")
            flags.append(f"{what}: weak, the overshoot ({values[key]:.2f} %) is within three "
                         f"times the smoothed noise about the steady state ({floor:.2f} %)")
    if len(runs) < 2:
        flags.append("one step only: no run-to-run spread, no intervals")
    extra.update({f"{k}_sd": sd for k, sd in spread.items()})
    return values, intervals, extra, runs, flags


def measure(logs, mapping=None, *, test="sweep", convention=None, frequency_hz=FREQUENCY_HZ,
            f_low=0.2, f_high=3.8, rate_hz=None, cutoff_hz=10.0, offset_s=1.0, speed_kmh=None,
            speed_tolerance_kmh=2.0) -> Measurement:
    """Read, prepare and estimate measured logs.

    Parameters
    ----------
    logs : str, Path, MeasuredLog, PreparedLog or a list of them
        The logs (several: each run is one more record, averaged).
    mapping : str, Path or dict, optional
        Channel mapping for files (:func:`rollmatch.measured.logs.read_log`).
    test : {"sweep", "stepped", "step"}
        What the logs hold: swept-sine runs, stepped-sine runs (one frequency each) or
        step-steer runs.
    convention : {"ISO", "SAE"}, optional
        The logs' sign convention, overriding the mapping's.
    frequency_hz : float
        Metric frequency [Hz] (sweep).
    f_low, f_high : float
        The swept band [Hz] (sweep).
    rate_hz, cutoff_hz, offset_s, speed_kmh, speed_tolerance_kmh : float
        The preparation's uniform rate [Hz] (default the log's), low-pass cut-off [Hz],
        straight-ahead start [s], stated speed [km/h] (default each run's mean) and its
        tolerance [km/h] (:func:`rollmatch.measured.prepare.prepare_log`).

    Returns
    -------
    Measurement
    """
    from rollmatch.measured.logs import MeasuredLog, read_log
    from rollmatch.measured.prepare import PreparedLog, prepare_log

    if test not in TESTS:
        raise InputError("test", test, f"must be one of {', '.join(TESTS)}")
    if not (isinstance(f_low, int | float) and isinstance(f_high, int | float)
            and 0 < f_low < frequency_hz < f_high):
        raise InputError("frequency_hz", frequency_hz,
                         f"must lie inside the swept band ({f_low}–{f_high} Hz)")
    items = logs if isinstance(logs, list | tuple) else [logs]
    if not items:
        raise InputError("logs", [], "give at least one log")
    prepared = []
    for it in items:
        if isinstance(it, PreparedLog):
            prepared.append(it)
            continue
        lg = it if isinstance(it, MeasuredLog) else read_log(it, mapping, convention)
        prepared.append(prepare_log(lg, rate_hz=rate_hz, cutoff_hz=cutoff_hz,
                                    offset_s=offset_s, speed_kmh=speed_kmh,
                                    speed_tolerance_kmh=speed_tolerance_kmh))
    flags = [f"{lg.source}: {f}" for lg in prepared for f in lg.flags]
    for lg in prepared:  # the steer must move well above its own noise
        x = np.concatenate([s.channels["steering_wheel_angle"] for s in lg.segments])
        sd_noise = np.sqrt(lg.noise_density.get("steering_wheel_angle", 0.0) * lg.rate_hz / 2)
        rms = float(np.sqrt(np.mean(x**2)))
        if not rms > max(5.0 * sd_noise, np.deg2rad(0.05)):
            raise InputError(f"{lg.source}: steering_wheel_angle", f"{np.rad2deg(rms):.3g} deg",
                             "the steer hardly moves (RMS against its straight-ahead noise "
                             f"{np.rad2deg(sd_noise):.2g} deg): nothing to estimate")
    if test == "sweep":
        values, intervals, extra, frf, runs, more = _sweep(prepared, frequency_hz, f_low,
                                                           f_high)
        return Measurement(test=test, logs=prepared, values=values, intervals=intervals,
                           extra=extra, frf=frf, runs=runs, flags=flags + more,
                           frequency_hz=float(frequency_hz))
    if test == "stepped":
        values, intervals, extra, frf, runs, more = _stepped(prepared, frequency_hz)
        return Measurement(test=test, logs=prepared, values=values, intervals=intervals,
                           extra=extra, frf=frf, runs=runs, flags=flags + more,
                           frequency_hz=float(frequency_hz))
    values, intervals, extra, runs, more = _step(prepared)
    return Measurement(test=test, logs=prepared, values=values, intervals=intervals,
                       extra=extra, runs=runs, flags=flags + more)
