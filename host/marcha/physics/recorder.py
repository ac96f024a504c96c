"""The bridge's walk recorder: what marcha.physics.bridge needs to know about the walk the SITL plays
(its start, from the servo goals alone), the push it applies at its phase, and the walk's record for
the figures of marcha.physics.walk_figures.metrics.

The SITL's firmware does not tell the physics when it walks; the recorder finds it in the goals:

- the stand's release (the bridge's stand, docs/physics.md "The stand": every servo with torque on
  and unchanged goals for 20 ms) is the moment the physics starts to run;
- the walk starts at the first goal change after the release: the firmware holds its standing pose
  (the plan's first pose) from TORQUE on until START, and its first walk tick sends the plan's first
  instant (with the sag feed-forward, which differs from the standing pose by up to 2 units; a walk
  whose first tick equals its stand is seen one tick late, 10 ms);
- the push's walk time (marcha.physics.disturb.push_time_s, from the gait parameters) is counted
  from that frame: the force starts at the lockstep frame walk start + round(walk time / 1 ms).

The record has one row every 10 ms of lockstep time, on the walk's 10 ms grid from its start (before
it, on a grid from the release): the rows marcha.physics.walk.play records (torso, CoM, CoP of the
floor reaction averaged over the 10 ms, soles, torques, deflections, contacts), with times in
lockstep seconds. ``save`` writes it as a .npz (``load`` reads it back) with the release, the walk's
start, the pushes applied and the fall (torso past 45 deg, hip below half its height, or anything
but a sole on the ground; the bridge can stop at it).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from marcha.physics import walk

SAMPLE_FRAMES = 10       # one row every 10 lockstep frames of 1 ms (the servo tick)


class WalkRecorder:
    def __init__(self, push=None, push_time_s: float | None = None, stop_on_fall: bool = False):
        """push: a marcha.physics.disturb.Push applied push_time_s after the walk's start (walk time)."""
        self.push, self.push_time_s = push, push_time_s
        self.stop_on_fall = stop_on_fall
        self.rec = walk.Record()
        self.release_frame: int | None = None
        self.walk_frame: int | None = None
        self.step_s = 0.001
        self.hip0_z = None
        self.fell_at_s: float | None = None
        self.stopped = False
        self._last_goals = None
        self._prev = None
        self._grid0: int | None = None
        self.pushes: list[dict] = []

    def before_step(self, world, frame: int, goals, on_stand: bool, step_us: int) -> None:
        """Called by bridge.serve for each command frame, after the registers reach the world and
        before it steps (on_stand: the robot still held)."""
        self.step_s = step_us * 1e-6
        if on_stand:
            self._last_goals = list(goals)
            return
        if self.release_frame is None:
            self.release_frame = frame
            self.hip0_z = float(world.torso_pose()[0][2])
            self._prev = world.momentum()
            self._grid0 = frame
        elif self.walk_frame is None and list(goals) != self._last_goals:
            self.walk_frame = frame
            self._prev = world.momentum()
            self._grid0 = frame
            if self.push is not None:
                p = self.push
                self.pushes.append(world.push(p.dv_m_s, p.angle_deg, p.duration_s,
                                              at_s=world.time_s + self.push_time_s))
        self._last_goals = list(goals)

    def after_step(self, world, frame: int, on_stand: bool) -> bool:
        """Called after the world stepped and the state went out; False: stop serving (a fall with
        stop_on_fall)."""
        if on_stand or self._grid0 is None or (frame + 1 - self._grid0) % SAMPLE_FRAMES:
            return True
        snap = world.momentum()
        walk._sample(world, self.rec, (frame + 1) * self.step_s, world.floor_cop(self._prev, snap)[0])
        self._prev = snap
        if self.fell_at_s is None and walk.fallen(self.rec, self.hip0_z):
            self.fell_at_s = (frame + 1) * self.step_s
            if self.stop_on_fall:
                self.stopped = True
                return False
        return True

    def save(self, path: str | Path) -> None:
        def t(f):
            return np.nan if f is None else f * self.step_s
        a = self.rec.arrays()
        np.savez(Path(path), **a, release_s=t(self.release_frame), walk_start_s=t(self.walk_frame),
                 fell_at_s=np.nan if self.fell_at_s is None else self.fell_at_s, stopped=self.stopped,
                 hip0_z=np.nan if self.hip0_z is None else self.hip0_z, pushes=json.dumps(self.pushes))


def load(path: str | Path) -> dict:
    """A record of WalkRecorder.save: the Record's arrays (times in lockstep s) and release_s,
    walk_start_s, fell_at_s (NaN: none), stopped, hip0_z, pushes (list of dicts)."""
    with np.load(Path(path), allow_pickle=False) as z:
        out = {k: z[k] for k in z.files}
    for k in ("release_s", "walk_start_s", "fell_at_s", "hip0_z"):
        out[k] = float(out[k])
    out["stopped"] = bool(out["stopped"])
    out["pushes"] = json.loads(str(out["pushes"]))
    return out
