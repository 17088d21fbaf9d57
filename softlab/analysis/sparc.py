"""SPARC, the spectral arc length smoothness index of a speed profile (Balasubramanian et al.).

SPARC is the negative arc length of the normalised Fourier magnitude
spectrum of the speed, over the band where that spectrum is significant:
smoother movements have fewer, lower spectral components and a shorter arc,
so SPARC is negative and **closer to zero is smoother**. A ratio of two
SPARC values (both negative) is therefore above 1 when the numerator is the
*less* smooth one.

Definition (the published reference implementation's parameters):

- zero-pad the speed to ``nfft = 2**(ceil(log2 n) + padlevel)`` samples;
- ``M(f) = |FFT(speed)| / max |FFT(speed)|`` at ``f_k = k fs / nfft``;
- keep the bins with ``f ≤ fc``, then the contiguous run from the first to
  the last bin whose magnitude is ``≥ amp_th``;
- ``SAL = -Σ sqrt((Δf / (f_last - f_first))² + ΔM²)`` over that run.
"""

from __future__ import annotations

import math

import numpy as np

from softlab.errors import SoftlabError


def sparc(speed, fs: float, padlevel: int = 4, fc: float = 10.0, amp_th: float = 0.05):
    """Spectral arc length of a speed profile.

    ``speed``: 1-D samples (any unit: the spectrum is normalised); ``fs``:
    sampling rate (Hz); ``padlevel``: extra powers of two of zero padding;
    ``fc``: highest frequency considered (Hz); ``amp_th``: magnitude
    threshold (fraction of the peak) that bounds the band.

    Returns ``(sal, (freq, mag), (freq_sel, mag_sel))``: the index, the whole
    normalised spectrum (frequencies 0 … fs·(nfft-1)/nfft, Hz) and the band
    whose arc length was measured.
    """
    v = np.asarray(speed, dtype=float)
    if v.ndim != 1 or v.size < 2:
        raise SoftlabError("sparc needs a 1-D speed profile of at least 2 samples")
    if not np.all(np.isfinite(v)):
        raise SoftlabError("sparc: the speed profile has non-finite samples")
    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0):
        raise SoftlabError(f"sparc: fs must be positive (Hz), got {fs:g}")
    if not (fc > 0) or not (0 < amp_th < 1) or int(padlevel) < 0:
        raise SoftlabError("sparc: need fc > 0, 0 < amp_th < 1 and padlevel >= 0")
    nfft = 1 << (int(math.ceil(math.log2(v.size))) + int(padlevel))
    spectrum = np.abs(np.fft.fft(v, nfft))
    peak = float(spectrum.max())
    if peak == 0.0:
        raise SoftlabError("sparc: the speed profile is zero everywhere; smoothness is undefined")
    mag = spectrum / peak
    freq = np.arange(nfft) * (fs / nfft)
    low = freq <= fc
    f_low, m_low = freq[low], mag[low]
    above = np.flatnonzero(m_low >= amp_th)
    first, last = int(above[0]), int(above[-1])
    f_sel, m_sel = f_low[first : last + 1], m_low[first : last + 1]
    if f_sel.size < 2:
        return 0.0, (freq, mag), (f_sel, m_sel)
    span = f_sel[-1] - f_sel[0]
    sal = -float(np.sum(np.sqrt((np.diff(f_sel) / span) ** 2 + np.diff(m_sel) ** 2)))
    return sal, (freq, mag), (f_sel, m_sel)
