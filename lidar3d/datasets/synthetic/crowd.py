"""Pedestrians for synthetic worlds: goal-driven walkers with a leg gait, standing people and groups.

Each person is a centre trajectory plus two legs. At laser height a leg is a circle (radius 5-8 cm);
while walking the legs swing forward/backward in anti-phase around the centre with an amplitude that
grows with speed, and they stand side by side (hip half-width apart) when still. The person centre is
the midpoint of the legs, which is the label a 2D detector regresses.

The simulation runs once per sequence (a Python loop over time steps, vectorised over people) and is
then read at any step, so consecutive scans see the same people a little further along: temporal
coherence for DR-SPAAM. Units: metres, seconds, radians.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .indoor_layout import Layout2D

PERSON_RADIUS = 0.3  # body radius used for steering around people and obstacles


@dataclass
class CrowdTrack:
    """Simulated people over ``S`` steps for ``N`` persons.

    centers [S, N, 2], headings [S, N], speeds [S, N], phase [S, N] (gait phase, radians);
    per person: leg_radius [N], hip_half [N] (lateral leg offset), swing [N] (max forward leg offset
    at full speed), stance [N] (fixed forward leg offset of standing people), walking [N] bool,
    group [N] int (-1 = alone).
    """

    centers: np.ndarray
    headings: np.ndarray
    speeds: np.ndarray
    phase: np.ndarray
    leg_radius: np.ndarray
    hip_half: np.ndarray
    swing: np.ndarray
    stance: np.ndarray
    walking: np.ndarray
    group: np.ndarray

    @property
    def num_persons(self) -> int:
        return self.centers.shape[1]

    def legs(self, step: int) -> np.ndarray:
        """Leg circles at ``step``: [N, 2, 3] as (x, y, r) for the left and right leg."""
        c, h = self.centers[step], self.headings[step]
        amp = self.swing * np.clip(self.speeds[step] / 1.2, 0.0, 1.0)
        fwd = amp * np.sin(self.phase[step]) + self.stance                     # [N]
        f = np.stack([np.cos(h), np.sin(h)], -1)                                # forward unit [N, 2]
        lat = np.stack([-np.sin(h), np.cos(h)], -1)                             # left unit [N, 2]
        left = c + fwd[:, None] * f + self.hip_half[:, None] * lat
        right = c - fwd[:, None] * f - self.hip_half[:, None] * lat
        r = self.leg_radius[:, None]
        return np.stack([np.c_[left, r], np.c_[right, r]], axis=1)


def _sample_in_box(rng, box, n, margin):
    lo = box[:2] + margin
    hi = box[2:] - margin
    return lo + rng.random((n, 2)) * (hi - lo)


def simulate_crowd(rng: np.random.Generator, layout: Layout2D, num_steps: int, dt: float,
                   num_walking: int, num_standing: int, num_groups: int, robot_xy: np.ndarray,
                   slow_fraction: float = 0.25) -> CrowdTrack:
    """Simulate walkers, standing people and standing conversation groups (2-4 people each).

    robot_xy [S, 2]: robot positions, which people keep clear of. Walkers pick random goals in the
    free box, steer around keep-out discs, walls, the robot and each other, and pause at goals now and
    then. A fraction walk slowly (elderly-care setting of DROW). Some walkers pair up and walk side by
    side (they share a group id).
    """
    box = layout.free_box
    group_sizes = rng.integers(2, 5, num_groups)
    n_group = int(group_sizes.sum())
    n = num_walking + num_standing + n_group
    walking = np.r_[np.ones(num_walking, bool), np.zeros(num_standing + n_group, bool)]
    group = np.full(n, -1, dtype=np.int64)

    pos = _sample_in_box(rng, box, n, 0.5)
    heading = rng.uniform(-np.pi, np.pi, n)
    # Conversation groups: members on a ring, facing its centre.
    start = num_walking + num_standing
    for g, size in enumerate(group_sizes):
        centre = _sample_in_box(rng, box, 1, 1.2)[0]
        ring = rng.uniform(0.45, 0.8)
        ang = rng.uniform(0, 2 * np.pi) + np.arange(size) * 2 * np.pi / size + rng.normal(0, 0.2, size)
        idx = np.arange(start, start + size)
        pos[idx] = centre + ring * np.stack([np.cos(ang), np.sin(ang)], -1)
        heading[idx] = ang + np.pi
        group[idx] = g
        start += size
    # Walking pairs: the second walker of a pair follows the first at its side.
    n_pairs = min(num_walking // 2, rng.poisson(0.15 * num_walking))
    pair_lead = np.arange(0, 2 * n_pairs, 2)
    follower = np.full(n, -1, dtype=np.int64)
    follower[pair_lead + 1] = pair_lead
    group[pair_lead] = num_groups + np.arange(n_pairs)
    group[pair_lead + 1] = num_groups + np.arange(n_pairs)
    side = rng.choice([-1.0, 1.0], n) * rng.uniform(0.55, 0.75, n)

    pref_speed = np.where(rng.random(n) < slow_fraction, rng.uniform(0.3, 0.6, n), rng.uniform(0.8, 1.6, n))
    goal = _sample_in_box(rng, box, n, 0.6)
    pause = np.zeros(n)
    speed = np.where(walking, pref_speed, 0.0)
    phase = rng.uniform(0, 2 * np.pi, n)
    cycle = rng.uniform(1.1, 1.5, n)
    sway_phase = rng.uniform(0, 2 * np.pi, (n, 2))

    keep = layout.keepout
    out_c = np.empty((num_steps, n, 2))
    out_h = np.empty((num_steps, n))
    out_s = np.empty((num_steps, n))
    out_p = np.empty((num_steps, n))
    base_pos = pos.copy()
    for t in range(num_steps):
        # --- walkers: goals, pauses, steering ---
        to_goal = goal - pos
        dist = np.linalg.norm(to_goal, axis=1)
        arrived = walking & (dist < 0.5) & (follower < 0)
        new_goal = _sample_in_box(rng, box, n, 0.6)
        u_pause = rng.random(n)
        pause_len = rng.uniform(1.0, 4.0, n)
        goal = np.where(arrived[:, None], new_goal, goal)
        pause = np.where(arrived & (u_pause < 0.3), pause_len, np.maximum(pause - dt, 0.0))
        lead = np.maximum(follower, 0)
        lead_dir = np.stack([np.cos(heading[lead]), np.sin(heading[lead])], -1)
        lead_left = np.stack([-lead_dir[:, 1], lead_dir[:, 0]], -1)
        follow_goal = pos[lead] + side[:, None] * lead_left + 0.6 * lead_dir
        goal = np.where((follower >= 0)[:, None], follow_goal, goal)
        pause = np.where(follower >= 0, pause[lead], pause)

        desired = goal - pos
        desired /= np.linalg.norm(desired, axis=1, keepdims=True) + 1e-9
        force = np.zeros((n, 2))
        if len(keep):
            d = pos[:, None, :] - keep[None, :, :2]                              # [N, K, 2]
            dn = np.linalg.norm(d, axis=-1) + 1e-9
            gap = dn - keep[None, :, 2] - PERSON_RADIUS
            force += ((np.exp(-gap / 0.25))[..., None] * d / dn[..., None]).sum(1)
        d = pos[:, None, :] - pos[None, :, :]
        dn = np.linalg.norm(d, axis=-1) + 1e-9
        w = np.exp(-(dn - 2 * PERSON_RADIUS) / 0.2) * (1 - np.eye(n)) * (group[:, None] != group[None, :]) \
            + np.exp(-(dn - 0.5) / 0.1) * (1 - np.eye(n)) * (group[:, None] == group[None, :])
        force += (w[..., None] * d / dn[..., None]).sum(1)
        d = pos - robot_xy[t]
        dn = np.linalg.norm(d, axis=1, keepdims=True) + 1e-9
        force += np.exp(-(dn - 0.7) / 0.3) * d / dn
        lo, hi = box[:2] + PERSON_RADIUS, box[2:] - PERSON_RADIUS
        force += np.exp(-(pos - lo) / 0.2) - np.exp(-(hi - pos) / 0.2)
        steer = desired + 0.8 * force
        target_heading = np.arctan2(steer[:, 1], steer[:, 0])
        turn = np.angle(np.exp(1j * (target_heading - heading)))
        max_turn = 2.5 * dt
        moving = walking & (pause <= 0)
        heading = np.where(moving, heading + np.clip(turn, -max_turn, max_turn), heading)
        target_speed = np.where(moving, pref_speed, 0.0)
        target_speed = np.where(follower >= 0, np.minimum(pref_speed[lead] * (0.8 + 0.4 * np.clip(
            np.linalg.norm(goal - pos, axis=1) / 0.6, 0, 1)), 1.8), target_speed)
        target_speed = np.where(moving, target_speed, 0.0)
        speed += (target_speed - speed) * min(1.0, dt / 0.4)
        step = speed[:, None] * dt * np.stack([np.cos(heading), np.sin(heading)], -1)
        pos = np.where(walking[:, None], np.clip(pos + step, lo, hi), pos)
        phase = phase + 2 * np.pi * speed * dt / cycle
        # Standing people sway slowly by about a centimetre.
        sway = 0.01 * np.sin(2 * np.pi * t * dt / 3.0 + sway_phase)
        out_c[t] = np.where(walking[:, None], pos, base_pos + sway)
        out_h[t] = heading
        out_s[t] = speed
        out_p[t] = phase

    stance = np.where(walking, 0.0, rng.uniform(-0.12, 0.12, n))
    return CrowdTrack(centers=out_c.astype(np.float32), headings=out_h.astype(np.float32),
                      speeds=out_s.astype(np.float32), phase=out_p.astype(np.float32),
                      leg_radius=rng.uniform(0.05, 0.08, n), hip_half=rng.uniform(0.07, 0.12, n),
                      swing=rng.uniform(0.15, 0.3, n), stance=stance, walking=walking, group=group)


def simulate_robot(rng: np.random.Generator, layout: Layout2D, num_steps: int, dt: float,
                   moving_prob: float = 0.5) -> np.ndarray:
    """Sensor poses [S, 3] (x, y, yaw) of a robot that stands still or drives slowly through the plan.

    A moving robot starts near one end of the free box, heads roughly along its long axis at
    0.2-0.8 m/s with a gently varying turn rate, and stops before it would leave the box.
    """
    box = layout.free_box
    size = box[2:] - box[:2]
    if rng.random() >= moving_prob:
        xy = _sample_in_box(rng, box, 1, min(0.8, 0.3 * size.min()))[0]
        yaw = rng.uniform(-np.pi, np.pi)
        jitter = rng.normal(0, 0.002, (num_steps, 3))  # localisation-level wobble
        return np.c_[np.tile(np.r_[xy, yaw], (num_steps, 1))[:, :2] + jitter[:, :2],
                     np.full(num_steps, yaw) + jitter[:, 2]]
    axis = int(np.argmax(size))
    direction = rng.choice([-1.0, 1.0])
    xy = _sample_in_box(rng, box, 1, min(0.8, 0.3 * size.min()))[0]
    xy[axis] = box[axis] + 0.15 * size[axis] if direction > 0 else box[axis + 2] - 0.15 * size[axis]
    yaw = (0.0 if axis == 0 else np.pi / 2) + (0.0 if direction > 0 else np.pi) + rng.normal(0, 0.3)
    v = rng.uniform(0.2, 0.8)
    omega = 0.0
    poses = np.empty((num_steps, 3))
    margin = 0.6
    for t in range(num_steps):
        poses[t] = (xy[0], xy[1], yaw)
        omega = 0.9 * omega + rng.normal(0, 0.05)
        yaw += omega * dt
        nxt = xy + v * dt * np.array([np.cos(yaw), np.sin(yaw)])
        if np.all(nxt > box[:2] + margin) and np.all(nxt < box[2:] - margin):
            xy = nxt
        else:
            v = 0.0
    return poses
