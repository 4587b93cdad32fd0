"""Zero-phase low-pass filtering of the contact force (EN 50317 / EN 50318).

EN 50318 (validation of simulation) and EN 50317 (measurement) evaluate the
contact force low-pass filtered at 20 Hz (frequency range 0 .. 20 Hz).  The standards prescribe the
band, not a particular filter; warpcat uses a Butterworth filter applied forwards
and backwards (``scipy.signal.sosfiltfilt``):

* the phase is exactly zero, so a filtered peak is not shifted in time (and thus
  not shifted along the line);
* the effective magnitude response is ``|H(f)|**2`` of the order-N Butterworth
  filter: maximally flat pass band, gain 0.5 (-6 dB) at the cut-off frequency and
  a roll-off of ``2 * 20 * N`` dB/decade above it;
* the filter is designed in second-order sections (``output="sos"``), which is
  numerically robust for low cut-off / sample-rate ratios.

No Warp import in this module: NumPy in, NumPy out.
"""
from __future__ import annotations

import numpy as np
import scipy.signal

__all__ = ["lowpass", "lowpass_gain", "butterworth_sos", "min_samples"]


def _check_design(sample_rate_hz: float, cutoff_hz: float, order: int) -> None:
    """Raise ValueError unless ``0 < cutoff_hz < sample_rate_hz / 2`` and ``order >= 1``.

    sample_rate_hz: sampling rate [Hz]; cutoff_hz: cut-off frequency [Hz]; order: filter order [-]
    """
    fs = float(sample_rate_hz)
    fc = float(cutoff_hz)
    if not np.isfinite(fs) or fs <= 0.0:
        raise ValueError(f"sample_rate_hz = {sample_rate_hz!r}: must be a finite positive number [Hz]")
    if not np.isfinite(fc) or fc <= 0.0:
        raise ValueError(f"cutoff_hz = {cutoff_hz!r}: must be a finite positive number [Hz]")
    if fc >= 0.5 * fs:
        raise ValueError(
            f"cutoff_hz = {fc:g} Hz: must be below the Nyquist frequency "
            f"sample_rate_hz / 2 = {0.5 * fs:g} Hz"
        )
    if isinstance(order, bool) or int(order) != order or int(order) < 1:
        raise ValueError(f"order = {order!r}: must be an integer >= 1")


def butterworth_sos(sample_rate_hz: float, cutoff_hz: float = 20.0, order: int = 4) -> np.ndarray:
    """Second-order sections of the digital Butterworth low-pass (single pass).

    Parameters
    ----------
    sample_rate_hz : sampling rate [Hz]
    cutoff_hz : -3 dB frequency of the single pass [Hz] (-6 dB after forward-backward)
    order : order N of the single-pass filter [-]

    Returns
    -------
    ndarray, shape (ceil(N/2), 6): sections for ``scipy.signal.sosfilt`` [-]
    """
    _check_design(sample_rate_hz, cutoff_hz, order)
    return scipy.signal.butter(int(order), float(cutoff_hz), btype="low", fs=float(sample_rate_hz), output="sos")


def min_samples(sample_rate_hz: float, cutoff_hz: float = 20.0, order: int = 4) -> int:
    """Smallest signal length accepted by :func:`lowpass` [samples].

    ``scipy.signal.sosfiltfilt`` extends the signal at both ends by odd reflection of
    ``padlen = 3 * (2 * n_sections + 1 - n_trailing_zero_coefficients)`` samples and
    requires strictly more samples than ``padlen``.

    Parameters
    ----------
    sample_rate_hz : sampling rate [Hz]; cutoff_hz : cut-off [Hz]; order : filter order [-]

    Returns
    -------
    int: minimum number of samples along the filtered axis [-]
    """
    sos = butterworth_sos(sample_rate_hz, cutoff_hz, order)
    # same formula as scipy.signal.sosfiltfilt's default padlen
    n_zeros = min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    padlen = 3 * (2 * len(sos) + 1 - n_zeros)
    return padlen + 1


def lowpass(
    signal: np.ndarray,
    sample_rate_hz: float,
    cutoff_hz: float = 20.0,
    order: int = 4,
    axis: int = -1,
) -> np.ndarray:
    """Zero-phase Butterworth low-pass filter (forward-backward), EN 50317/50318 0-20 Hz band.

    The order-``order`` Butterworth filter (``scipy.signal.butter(..., output="sos")``)
    is applied forwards and then backwards (``scipy.signal.sosfiltfilt``, odd-reflection
    padding at the ends).  Consequences:

    * zero phase: no time shift of the filtered signal;
    * effective magnitude response ``|H(f)|**2`` (see :func:`lowpass_gain`): flat pass
      band, gain exactly 0.5 (-6 dB) at ``cutoff_hz``, and approximately
      ``1 / (1 + (f / cutoff_hz)**(2 * order))`` elsewhere (analogue prototype;
      the digital filter differs slightly by the bilinear frequency warping);
    * the effective order is ``2 * order`` for the roll-off.

    Parameters
    ----------
    signal : array_like, the signal (e.g. contact force [N]); any unit, kept
    sample_rate_hz : sampling rate of ``signal`` along ``axis`` [Hz]
    cutoff_hz : cut-off frequency [Hz], default 20 Hz (EN 50317/50318); must be below
        the Nyquist frequency ``sample_rate_hz / 2``
    order : order of the single-pass Butterworth filter [-], default 4
    axis : axis of time [-]

    Returns
    -------
    ndarray of float, same shape and unit as ``signal``

    Raises
    ------
    ValueError : cut-off not below Nyquist, non-positive rate/cut-off, bad order,
        non-finite samples, or fewer samples than the filter's end padding needs
        (see :func:`min_samples`).
    """
    x = np.asarray(signal, dtype=float)
    sos = butterworth_sos(sample_rate_hz, cutoff_hz, order)
    if x.ndim == 0:
        raise ValueError("signal: must have at least one dimension (time along `axis`)")
    n = x.shape[axis]
    n_min = min_samples(sample_rate_hz, cutoff_hz, order)
    if n < n_min:
        raise ValueError(
            f"signal has {n} samples along axis {axis}: the order-{int(order)} zero-phase filter "
            f"needs at least {n_min} samples (sosfiltfilt end padding)"
        )
    if not np.all(np.isfinite(x)):
        n_bad = int(np.count_nonzero(~np.isfinite(x)))
        raise ValueError(f"signal contains {n_bad} non-finite value(s) (NaN/inf): cannot be filtered")
    return scipy.signal.sosfiltfilt(sos, x, axis=axis)


def lowpass_gain(
    freq_hz: np.ndarray | float,
    sample_rate_hz: float,
    cutoff_hz: float = 20.0,
    order: int = 4,
) -> np.ndarray:
    """Theoretical amplitude gain of :func:`lowpass` at given frequencies [-].

    The forward-backward filter has the real, non-negative response
    ``|H(e^{j 2 pi f / fs})|**2`` where ``H`` is the single-pass digital Butterworth
    filter, evaluated with ``scipy.signal.freqz_sos`` (``sosfreqz``).  At ``cutoff_hz``
    the gain is 0.5.

    Parameters
    ----------
    freq_hz : frequency or frequencies [Hz], 0 .. sample_rate_hz / 2
    sample_rate_hz : sampling rate [Hz]; cutoff_hz : cut-off [Hz]; order : single-pass order [-]

    Returns
    -------
    ndarray of float, shape of ``freq_hz``: amplitude gain (output / input amplitude) [-]
    """
    sos = butterworth_sos(sample_rate_hz, cutoff_hz, order)
    f = np.asarray(freq_hz, dtype=float)
    freqz = getattr(scipy.signal, "freqz_sos", None) or scipy.signal.sosfreqz
    _, h = freqz(sos, worN=np.atleast_1d(f).ravel(), fs=float(sample_rate_hz))
    return (np.abs(h) ** 2).reshape(f.shape)
