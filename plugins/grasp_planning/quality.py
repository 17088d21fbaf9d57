"""Robust grasp quality without learned weights: force closure under Monte-Carlo pose and depth noise.

Facts.md ("Grasp planning"): pretrained GQ-CNN weights are not fetched, so the default quality is
analytic. For each candidate, ``samples`` perturbed copies are drawn from the seeded generator passed
in: the grasp centre moves by N(0, σ_xy) metres (converted to pixels at the jaw plane) in u and v, the
jaw angle by N(0, σ_angle), and every sample of the depth profile along the jaw line gets N(0, σ_depth)
(the sensor's noise). The jaws are closed again on each copy (:func:`.sampler.close_jaws`) and the
copy is in force closure when both jaws found the object, neither landed on it, and the line between
the two contacts lies inside both friction cones (two point contacts with friction μ: the outward
normal at each contact within atan μ of the jaw that pushes on it — Nguyen's two-finger condition,
in the image plane as Dex-Net's sampler tests it). The quality is the fraction of copies in force
closure, in [0, 1].

A quality function is any callable ``q(scene, batch, rng) -> np.ndarray (n,)`` in [0, 1];
:class:`.gqcnn.GQCNNQuality` is the other one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from softlab.errors import SoftlabError

from .sampler import DepthScene, close_jaws, profile_steps


@dataclass(frozen=True)
class Batch:
    """Candidates to score: centres (px), jaw angles (rad), jaw-plane depths (m), and the jaw model."""

    u: np.ndarray
    v: np.ndarray
    angle: np.ndarray
    depth: np.ndarray
    width: float  # jaw opening (m)
    depth_offset: float = 0.015
    clearance: float = 0.005

    def __len__(self) -> int:
        return len(self.u)


@dataclass(frozen=True)
class AnalyticQuality:
    """Probability of force closure under pose and depth noise (module docstring). Defaults are
    softlab's: 2.5 mm and 5° of pose noise, 2.5 mm of depth noise, 16 copies per candidate."""

    friction: float = 0.8
    samples: int = 16
    sigma_xy: float = 0.0025
    sigma_angle_deg: float = 5.0
    sigma_depth: float = 0.0025

    def __post_init__(self):
        for k, lo, hi in (("friction", 0.0, 10.0), ("sigma_xy", 0.0, 0.1), ("sigma_angle_deg", 0.0, 90.0),
                          ("sigma_depth", 0.0, 0.1)):
            x = getattr(self, k)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and lo <= x <= hi):
                raise SoftlabError(f"analytic quality: {k} must be a number in {lo}…{hi}, got {x!r}")
        if not (isinstance(self.samples, int) and 1 <= self.samples <= 1000):
            raise SoftlabError(f"analytic quality: samples must be an integer in 1…1000, got {self.samples!r}")

    def __call__(self, scene: DepthScene, batch: Batch, rng: np.random.Generator) -> np.ndarray:
        n, m = len(batch), self.samples
        if n == 0:
            return np.zeros(0)
        z = np.repeat(np.maximum(np.asarray(batch.depth, float), 1e-3), m)
        px_per_m = np.array([scene.K.fx, scene.K.fy])[None, :] / z[:, None]
        du = rng.normal(0.0, self.sigma_xy, size=(n * m, 2)) * px_per_m
        da = rng.normal(0.0, math.radians(self.sigma_angle_deg), size=n * m)
        noise = rng.normal(0.0, self.sigma_depth, size=(n * m, profile_steps(scene, batch.width))) \
            if self.sigma_depth > 0 else None
        jaws = close_jaws(scene, np.repeat(batch.u, m) + du[:, 0], np.repeat(batch.v, m) + du[:, 1],
                          np.repeat(batch.angle, m) + da, width=batch.width, depth_offset=batch.depth_offset,
                          clearance=batch.clearance, noise=noise)
        cone = math.cos(math.atan(self.friction))
        closure = jaws.ok & (jaws.cos1 > cone) & (jaws.cos2 > cone)
        return closure.reshape(n, m).mean(axis=1)
