"""SPARC smoothness index (softlab.analysis.sparc)."""

import numpy as np
import pytest

from softlab.analysis.sparc import sparc
from softlab.errors import SoftlabError


def test_gaussian_speed_golden():
    """Published reference implementation (siva82kb/SPARC), as quoted in the published facts: exp(-5t²),
    t = arange(-1, 1, 0.01), fs = 100 Hz → -1.414031261710479."""
    t = np.arange(-1, 1, 0.01)
    sal, (f, m), (fs_, ms) = sparc(np.exp(-5 * t**2), 100.0)
    # 1e-9: ten digits of the published value; an FFT's last bits differ between builds and CPUs
    assert sal == pytest.approx(-1.414031261710479, abs=1e-9)
    assert m.max() == pytest.approx(1.0) and f[0] == 0.0
    assert len(f) == 2 ** (8 + 4)  # nfft = 2^(ceil(log2 200) + 4)
    assert fs_[-1] <= 10.0 and ms.min() >= 0.05 - 1e-12


def test_minimum_jerk_golden():
    """Minimum-jerk speed 30τ²-60τ³+30τ⁴, T = 1 s, 101 samples at 100 Hz → -1.405829324421465 (published facts)."""
    tau = np.linspace(0, 1, 101)
    assert sparc(30 * tau**2 - 60 * tau**3 + 30 * tau**4, 100.0)[0] == pytest.approx(-1.405829324421465, abs=1e-9)


def test_submovements_are_less_smooth_and_amplitude_does_not_matter():
    """Two overlapping bell-shaped submovements have a longer spectral arc (more negative) than one;
    SPARC is invariant to the speed's scale (the spectrum is normalised)."""
    t = np.arange(0, 2, 0.01)
    one = np.exp(-((t - 1) ** 2) / 0.02)
    two = np.exp(-((t - 0.7) ** 2) / 0.01) + np.exp(-((t - 1.3) ** 2) / 0.01)
    assert sparc(two, 100)[0] < sparc(one, 100)[0] < 0
    assert sparc(7.5 * one, 100)[0] == pytest.approx(sparc(one, 100)[0], abs=1e-9)


def test_bad_input():
    for bad in ([1.0], np.zeros(50), [0, np.nan, 1], np.ones((3, 3))):
        with pytest.raises(SoftlabError):
            sparc(bad, 100)
    with pytest.raises(SoftlabError):
        sparc(np.ones(10), 0)
