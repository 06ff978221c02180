"""The virtual tutor: a ground-truth planner demonstrating the task with keyboard-style commands.

`VirtualTutor(layout).act(truth)` returns a `TutorCommand` each control tick.
It plans with A* on the layout's inflated occupancy grid from wherever the
rover is (so it can also take over mid-run, replanning when the rover is off
the path), drives to just in front of the door along the door's centre line,
and then, if a door motor is present (`truth.door_motor`), opens the door
(door = 1 from 0.7 m away; door = 0 is demonstrated while far), waits
only if it is not open yet, drives into area B towards the goal, closes the
door (door = 0) once the rover is wholly past the wall, and stops the
moment the task is complete (`done`; no idling at the goal: the stop trap).
Without a motor it drives to the door, faces it, stops and is `finished`;
the door command stays None. Deterministic: a function of the truth sequence.

Steering is reactive (REACTIVE, measured with benchmarks/paper_inprocess.py): the
demonstrations should be a function of what the learners perceive, not of the
planner's hidden path. In A the tutor heads straight for the door centre (white
centred in the camera) whenever the straight line is free of obstacles and meets
the wall at most MAX_APPROACH off the centre line (or the rover is already close
in front of the door); only otherwise does it follow the A* path around what
blocks it. Keys come from fixed thresholds of the bearing error (no hysteresis):
forward, arc beyond ARC_AT, spin beyond SPIN_AT, and always spin LEFT when the
target is out of the camera's view (SEARCH_LEFT). Once the door is open it aims
OPEN_TARGET past the wall (the open panel takes the white blob north; the green
marker comes into view). From THROUGH_AT before the wall it heads for the goal.
The clearance escape is off while heading through the opening (the rover fits).
2 demos + 2 corrections, stage 3 success on 1000-1009 / 2000-2009: A* pursuit
40 % / 20 %, reactive 60 % / 20 % (door reached 90 % / 70 %, was 50 % / 50 %).

The door opens late (OPEN_AT 0.7 m, WAIT_AT 0.3 m; were 1.0 and 0.45): the rover
lines up on the shut door, whose white blob marks the opening's centre (the open
panel's blob slides off to the north jamb), and the door is open by the time the rover gets
there, so the tutor never demonstrates a stop (0 wait ticks over 30 seeds; the stop
trap). Measured with benchmarks/paper_inprocess.py, 3 teaching replicates x 20 seeds:
stage 3 18/60 against 3/60, stage 2 door reached 26/60 against 16/60; the tutor
alone still completes 100/100 seeds with no collision (13.4 s mean, was 14.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from services.world.grid import Grid
from services.tutor.pursuit import (
    ARC_LEFT,
    ARC_RIGHT,
    BACK,
    FORWARD,
    SPIN_LEFT,
    SPIN_RIGHT,
    STOP,
    Pursuit,
    _segment_clear,
    resample,
    smooth,
    wrap,
)
from services.world.layout import DOOR_OPEN, ROVER_RADIUS, WALL_T, Layout

APPROACH_BACK = 0.5  # m in front of the door where the approach line starts
THROUGH = 0.8  # m past the wall on the centre line before turning to the goal
OPEN_AT = 0.7  # m from the door centre: command the door open
OPEN_ENOUGH = 0.85 * DOOR_OPEN
WAIT_AT = 0.3  # m before the wall: stop there if the door is not open enough
REPLAN_OFF = 0.35  # m cross-track error that triggers a replan
SAFE = ROVER_RADIUS + 0.12
ESCAPE_IN, ESCAPE_OUT = ROVER_RADIUS + 0.02, ROVER_RADIUS + 0.08  # centre clearance, m
STUCK_TICKS, UNSTICK_TICKS = 10, 10
REACTIVE = True  # bearing steering (else: pure pursuit of the A* path everywhere)
REACTIVE_GIVE_UP_S = 20.0  # a reactive run not done by then pure-pursues its A* path instead
MAX_APPROACH = math.radians(30)  # widest angle off the centre line to head for the door
CHECK_BEFORE = 0.35  # m before the wall: the straight line is checked up to here
LINE_CLEAR = ROVER_RADIUS + 0.06  # clearance the straight line needs
THROUGH_AT = 0.2  # m before the wall: from here on, head for the goal
GOAL_STOP = 0.12  # m from the goal: stop there (waiting for the door to close)
ARC_AT, SPIN_AT = 0.12, 0.5  # rad bearing error: arc beyond, spin beyond
SEARCH_LEFT = True  # spin always left when the target is beyond SEARCH_AT
NEAR_DOOR, NEAR_OFF = 0.6, 0.25  # m: this close to the wall and the line, head for the door
DOORWAY_OFF = 0.12  # m off the centre line in the doorway: no clearance escape
OPEN_TARGET = 0.3  # m past the wall to aim at once the door is open (0: the door centre)
# m open from which the green marker is in view and the tutor aims OPEN_TARGET past the
# wall: 0.5 was radians of the hinged door's swing (a third open); kept as the measured
# figures had it, it now means most of the sliding door's 0.62 m
GREEN_IN_VIEW = 0.5
SEARCH_AT = 0.56  # rad: about half the camera's horizontal field of view


def bearing_key(err: float) -> tuple[float, float]:
    """Discrete key from thresholds of the bearing error (no hysteresis): what a person
    does keeping the door centred in view."""
    a = abs(err)
    if SEARCH_LEFT and a > SEARCH_AT:
        return SPIN_LEFT
    if a > SPIN_AT:
        return SPIN_LEFT if err > 0 else SPIN_RIGHT
    if a > ARC_AT:
        return ARC_LEFT if err > 0 else ARC_RIGHT
    return FORWARD


@dataclass(frozen=True)
class TutorCommand:
    left: float | None
    right: float | None
    door: float | None
    phase: str = ""
    done: bool = False


class VirtualTutor:
    def __init__(self, layout: Layout, control_hz: int = 20) -> None:
        self.layout, self.control_hz = layout, control_hz
        self.reactive = REACTIVE
        self.ticks = 0
        self.grid = Grid(layout)
        self.tight = Grid(layout, radius=ROVER_RADIUS - 0.025, comfort=0.1)  # to get out of gaps
        wx, dy = layout.wall_x, layout.door_y
        self.approach = (wx - APPROACH_BACK, dy)
        self.through = (wx + THROUGH, dy)
        self.pursuit: Pursuit | None = None
        self.door_cmd = 0.0
        self.closed_after = False
        self.done = False
        self.finished = False  # nothing more to do: done, or stopped at a door it cannot open
        self.phase = "start"
        self.escaping = False
        self.direct = False
        self.door_opening = 0.0
        self.touching = 0  # consecutive ticks in collision
        self.unstick = 0  # ticks left of a forced move out of a stuck contact
        self.unstick_key = BACK

    # --- planning ----------------------------------------------------------------
    def plan(self, x: float, y: float) -> None:
        """A path from (x, y): A* to the approach point, then the door's centre line to the goal."""
        lay, start, lead = self.layout, (x, y), [(x, y)]
        if not self.grid.free(x, y):  # e.g. a takeover in a gap: leave it on the tight grid
            out = self.tight.astar((x, y), self.approach) or []
            k = next((k for k, q in enumerate(out) if self.grid.free(*q)), None)
            if k is not None:
                lead, start = [(x, y), *out[1 : k + 1]], out[k]
            else:
                start = self._nearest_free(x, y)
        on_line = abs(y - lay.door_y) < 0.12 and x > self.approach[0] - 0.05
        if x < lay.wall_x - 0.05 and not on_line:
            head = self.grid.astar(start, self.approach) or [start, self.approach]
            head = smooth(self.grid, head, SAFE)
            points = [*lead, *head[1:], self.through, lay.goal]
        elif x < self.through[0]:
            points = [(x, y), (max(x, lay.wall_x - 0.15), lay.door_y), self.through, lay.goal]
        else:
            points = [(x, y), lay.goal]
        self.pursuit = Pursuit(resample(points))

    def _nearest_free(self, x: float, y: float) -> tuple[float, float]:
        if self.grid.free(x, y):
            return (x, y)
        ci, cj = self.grid.to_cell(x, y)
        for r in range(1, 20):
            cells = [
                (ci + di, cj + dj)
                for di in range(-r, r + 1)
                for dj in range(-r, r + 1)
                if max(abs(di), abs(dj)) == r
            ]
            for i, j in sorted(cells, key=lambda c: (math.hypot(c[0] - ci, c[1] - cj), c)):
                if 0 <= i < self.grid.nx and 0 <= j < self.grid.ny and not self.grid.blocked[j, i]:
                    return self.grid.to_point(i, j)
        return (x, y)

    # --- acting ------------------------------------------------------------------
    def act(self, truth) -> TutorCommand:
        """One tick's command from ground truth (x, y, yaw, door_opening, door_motor, complete)."""
        lay, motor = self.layout, bool(truth.door_motor)
        x, y, yaw = truth.x, truth.y, truth.yaw
        self.door_opening = truth.door_opening
        if self.done or truth.complete:
            self.done = self.finished = True
            return self._cmd(STOP, motor, "done")
        if self.finished:
            return self._cmd(STOP, motor, self.phase)
        self.ticks += 1
        if self.reactive and self.ticks > REACTIVE_GIVE_UP_S * self.control_hz:
            self.reactive = False  # measured: 6 of 100 seeds loop reactively; A* gets there
            self.plan(x, y)
        if self.pursuit is None:
            self.plan(x, y)
        _, off = self.pursuit.progress(x, y)
        if off > REPLAN_OFF:
            self.plan(x, y)
        door_dist = math.hypot(x - lay.wall_x, y - lay.door_y)
        in_front = x < lay.wall_x
        if motor and not self.closed_after:
            if in_front and door_dist < OPEN_AT:
                self.door_cmd = 1.0
            elif x > lay.wall_x + WALL_T / 2 + ROVER_RADIUS + 0.05:  # wholly past the wall
                self.door_cmd, self.closed_after = 0.0, True
        escape = self._escape(truth)
        if escape is not None:
            return self._cmd(escape, motor, "escape")
        near_wall = in_front and lay.wall_x - x < WAIT_AT and abs(y - lay.door_y) < lay.door_width
        if near_wall and truth.door_opening < OPEN_ENOUGH:
            if not motor:
                return self._face_door(yaw)
            self.phase = "wait_door"
            return self._cmd(self._hold(STOP), motor, self.phase)
        self.phase = "to_door" if in_front else "to_goal"
        if not self.reactive:
            if not in_front and self.pursuit.remaining() < 0.06:
                return self._cmd(self._hold(STOP), motor, "wait_close")
            return self._cmd(self.pursuit.command(x, y, yaw), motor, self.phase)
        return self._reactive(x, y, yaw, motor)

    # --- the reactive policy -------------------------------------------------------
    def _direct(self, x: float, y: float) -> bool:
        """Whether the rover can head straight for the door centre: the line to it is
        free of obstacles and meets the wall at most MAX_APPROACH off the centre line."""
        lay = self.layout
        s, o = lay.wall_x - x, y - lay.door_y
        if s <= 0.0 or (s < NEAR_DOOR and abs(o) < NEAR_OFF):
            return True
        if math.atan2(abs(o), s) > MAX_APPROACH:
            return False
        end_x = lay.wall_x - CHECK_BEFORE
        if x >= end_x:
            return True
        t = (end_x - x) / s
        a = (x, y)
        b = (end_x, y - o * t)
        d = math.dist(a, b)
        if d < 1e-6:
            return True
        skip = min(0.12, d / 2) / d  # the rover's own spot may be tight
        a = (x + (b[0] - x) * skip, y + (b[1] - y) * skip)
        return _segment_clear(self.grid, a, b, LINE_CLEAR)

    def _reactive(self, x: float, y: float, yaw: float, motor: bool) -> TutorCommand:
        """Bearing steering with discrete keys: straight for the door centre when the line
        is clear (white centred in the image), the A* path only around what blocks it;
        in B straight for the goal (the green marker)."""
        lay = self.layout
        if x < lay.wall_x - THROUGH_AT:
            if self._direct(x, y):
                self.direct = True
                tx, ty = lay.wall_x, lay.door_y
                if OPEN_TARGET and self.door_opening > GREEN_IN_VIEW:  # aim past the door
                    tx = lay.wall_x + OPEN_TARGET
                phase = "to_door"
            else:
                if self.direct:
                    self.plan(x, y)
                    self.direct = False
                self.pursuit.progress(x, y)
                tx, ty = self.pursuit.target()
                phase = "around"
        else:
            if math.dist((x, y), lay.goal) < GOAL_STOP:
                return self._cmd(self._hold(STOP), motor, "wait_close")
            tx, ty = lay.goal
            phase = "to_goal"
        self.phase = phase
        err = wrap(math.atan2(ty - y, tx - x) - yaw)
        return self._cmd(self._hold(bearing_key(err)), motor, phase)

    def _clear(self, x: float, y: float) -> float:
        i, j = self.grid.to_cell(x, y)
        inside = 0 <= i < self.grid.nx and 0 <= j < self.grid.ny
        return float(self.grid.clearance[j, i]) if inside else 0.0

    def _escape(self, truth) -> tuple[float, float] | None:
        """Back or drive straight out when too close to something (e.g. a takeover against a
        wall) or stuck in a contact, before turning; None when normal steering applies."""
        x, y, yaw = truth.x, truth.y, truth.yaw
        self.touching = self.touching + 1 if truth.in_collision else 0
        ahead = self._clear(x + 0.1 * math.cos(yaw), y + 0.1 * math.sin(yaw))
        behind = self._clear(x - 0.1 * math.cos(yaw), y - 0.1 * math.sin(yaw))
        if self.touching >= STUCK_TICKS and not self.unstick:
            self.unstick, self.unstick_key = UNSTICK_TICKS, BACK if behind >= ahead else FORWARD
        if self.unstick:
            self.unstick -= 1
            if not self.unstick:
                self.plan(x, y)
            return self.pursuit.hold(self.unstick_key)
        here = self._clear(x, y)
        if self.reactive and self._into_doorway(x, y, yaw):
            here = max(here, ESCAPE_OUT)  # heading through the opening: the rover fits
        if not (self.escaping or here < ESCAPE_IN):
            return None
        if here >= ESCAPE_OUT or max(ahead, behind) <= here + 0.005:
            if self.escaping:
                self.escaping = False
                self.plan(x, y)
            return None
        self.escaping = True
        return self.pursuit.hold(BACK if behind > ahead else FORWARD)

    def _into_doorway(self, x: float, y: float, yaw: float) -> bool:
        """In the doorway near its centre, or just before it heading through the opening."""
        lay = self.layout
        if abs(x - lay.wall_x) < 0.35 and abs(y - lay.door_y) < DOORWAY_OFF:
            return True
        if not (lay.wall_x - 0.4 < x < lay.wall_x) or abs(y - lay.door_y) > 0.3:
            return False
        if math.cos(yaw) < 0.5:
            return False
        cross = y + (lay.wall_x - x) * math.tan(yaw)
        return abs(cross - lay.door_y) < DOORWAY_OFF

    def _face_door(self, yaw: float) -> TutorCommand:
        """No motor: turn to face the door, then stop for good."""
        key = self.pursuit.steer(wrap(0.0 - yaw))
        if key == FORWARD:
            self.finished, self.phase = True, "at_door"
            return self._cmd(STOP, False, self.phase)
        return self._cmd(key, False, "face_door")

    def _hold(self, key):
        return self.pursuit.hold(key)

    def _cmd(self, key, motor: bool, phase: str) -> TutorCommand:
        return TutorCommand(
            left=key[0],
            right=key[1],
            door=self.door_cmd if motor else None,
            phase=phase,
            done=self.done,
        )
