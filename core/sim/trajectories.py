"""Scripted vehicle trajectories and the navigation a DVL/INS would report along them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


class Trajectory:
    """t (s, array) -> position (N, 3) NED and roll/pitch/yaw (N, 3)."""

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError


@dataclass
class Orbit(Trajectory):
    """Circle a target at a wobbling radius, nose towards it, with heading sweeps and heave/pitch
    excursions (so the target drifts in and out of the fan and the aperture)."""

    center: tuple[float, float]
    radius: float = 6.0
    depth: float = 1.0
    speed: float = 0.4
    radius_wobble: float = 2.5
    wobble_period: float = 37.0
    heading_sweep: float = np.radians(35)
    sweep_period: float = 23.0
    heave: float = 0.4
    pitch_amp: float = np.radians(4)
    phase0: float = 0.0

    def sample(self, t):
        t = np.asarray(t, float)
        r = self.radius + self.radius_wobble * np.sin(2 * np.pi * t / self.wobble_period)
        ang = self.phase0 + self.speed * t / self.radius
        cx, cy = self.center
        x = cx + r * np.cos(ang)
        y = cy + r * np.sin(ang)
        z = self.depth + self.heave * np.sin(2 * np.pi * t / 17.0)
        yaw = np.arctan2(cy - y, cx - x) + self.heading_sweep * np.sin(2 * np.pi * t / self.sweep_period)
        pitch = self.pitch_amp * np.sin(2 * np.pi * t / 11.0)
        roll = np.radians(1.5) * np.sin(2 * np.pi * t / 7.0)
        return np.stack([x, y, z], 1), np.stack([roll, pitch, _wrap(yaw)], 1)


@dataclass
class Transect(Trajectory):
    """Piecewise-straight runs through waypoints at constant speed, heading along the leg."""

    waypoints: np.ndarray
    speed: float = 1.0
    depth: float = 1.0
    loop: bool = True

    def sample(self, t):
        t = np.asarray(t, float)
        w = np.asarray(self.waypoints, float)
        if self.loop:
            w = np.vstack([w, w[:1]])
        seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
        cum = np.concatenate([[0], np.cumsum(seg)])
        s = self.speed * t
        s = s % cum[-1] if self.loop else np.clip(s, 0, cum[-1])
        i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
        a = (s - cum[i]) / seg[i]
        xy = w[i] + a[:, None] * (w[i + 1] - w[i])
        d = w[i + 1] - w[i]
        yaw = np.arctan2(d[:, 1], d[:, 0])
        z = np.full(len(t), self.depth)
        zeros = np.zeros(len(t))
        return np.column_stack([xy, z]), np.stack([zeros, zeros, yaw], 1)


@dataclass
class Lawnmower(Trajectory):
    """Survey lines along x, spaced along y, joined by semicircular U-turns (field mapping)."""

    x0: float
    x1: float
    y0: float
    y1: float
    spacing: float = 4.0
    speed: float = 0.8
    depth: float = 5.0

    def duration(self) -> float:
        """Seconds from the first leg's start to the last leg's end."""
        ys, L, turn = self._legs()
        return (len(ys) * L + (len(ys) - 1) * turn) / self.speed

    def _legs(self):
        ys = np.arange(self.y0, self.y1 + 1e-9, self.spacing)
        L = self.x1 - self.x0
        turn = np.pi * self.spacing / 2
        return ys, L, turn

    def sample(self, t):
        t = np.asarray(t, float)
        ys, L, turn = self._legs()
        per = L + turn
        s = self.speed * t
        leg = np.minimum((s // per).astype(int), len(ys) - 1)
        u = s - leg * per
        forward = leg % 2 == 0
        x = np.where(forward, self.x0 + np.minimum(u, L), self.x1 - np.minimum(u, L))
        y = ys[leg].astype(float)
        yaw = np.where(forward, 0.0, np.pi)
        in_turn = (u > L) & (leg < len(ys) - 1)
        a = np.clip((u - L) / turn, 0, 1) * np.pi
        rad = self.spacing / 2
        tx = np.where(forward, self.x1 + rad * np.sin(a), self.x0 - rad * np.sin(a))
        ty = ys[leg] + rad - rad * np.cos(a)
        tyaw = np.where(forward, a, np.pi + a)
        x = np.where(in_turn, tx, x)
        y = np.where(in_turn, ty, y)
        yaw = np.where(in_turn, tyaw, yaw)
        z = np.full(len(t), self.depth)
        roll = np.where(in_turn, np.radians(3.0), 0.0)
        return np.stack([x, y, z], 1), np.stack([roll, np.zeros(len(t)), _wrap(yaw)], 1)


@dataclass
class Hover(Trajectory):
    """Station keeping in front of a target with pitch and heave excursions (elevation becomes observable)."""

    position: tuple[float, float, float]
    yaw: float = 0.0
    heave: float = 0.5
    pitch_amp: float = np.radians(8)
    yaw_amp: float = np.radians(10)
    period: float = 15.0

    def sample(self, t):
        t = np.asarray(t, float)
        x, y, z = self.position
        w = 2 * np.pi * t / self.period
        pos = np.stack([np.full(len(t), x), np.full(len(t), y), z + self.heave * np.sin(w)], 1)
        rpy = np.stack([np.zeros(len(t)), self.pitch_amp * np.sin(1.3 * w), self.yaw + self.yaw_amp * np.sin(0.7 * w)], 1)
        return pos, rpy


@dataclass(frozen=True)
class NavNoise:
    """DVL/INS errors: white noise plus a slowly drifting bias, drifting faster through turns."""

    white_xyz: float = 0.02          # m
    white_rpy: float = np.radians(0.2)
    drift_xyz: float = 0.01          # m / sqrt(s) random walk
    turn_drift: float = 0.05         # extra m / sqrt(s) per rad/s of yaw rate
    drift_yaw: float = np.radians(0.02)

    def apply(self, t: np.ndarray, xyz: np.ndarray, rpy: np.ndarray, rng: np.random.Generator):
        """Returns (nav_xyz, nav_rpy, cov (N, 6, 6))."""
        n = len(t)
        dt = np.diff(t, prepend=t[0])
        yaw_rate = np.abs(np.gradient(np.unwrap(rpy[:, 2]), t)) if n > 1 else np.zeros(n)
        sig = (self.drift_xyz + self.turn_drift * yaw_rate) * np.sqrt(np.maximum(dt, 0))
        bias = np.cumsum(rng.standard_normal((n, 3)) * sig[:, None], axis=0)
        bias[:, 2] *= 0.2  # depth from a pressure sensor drifts little
        yaw_bias = np.cumsum(rng.standard_normal(n) * self.drift_yaw * np.sqrt(np.maximum(dt, 0)))
        nxyz = xyz + bias + rng.standard_normal((n, 3)) * self.white_xyz
        nrpy = rpy + rng.standard_normal((n, 3)) * self.white_rpy
        nrpy[:, 2] = _wrap(nrpy[:, 2] + yaw_bias)
        var_xyz = self.white_xyz**2 + np.cumsum(sig**2)
        cov = np.zeros((n, 6, 6))
        for k in range(3):
            cov[:, k, k] = var_xyz
            cov[:, 3 + k, 3 + k] = self.white_rpy**2
        cov[:, 5, 5] += np.cumsum(self.drift_yaw**2 * np.maximum(dt, 0))
        return nxyz, nrpy, cov
