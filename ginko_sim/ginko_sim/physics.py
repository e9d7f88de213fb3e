"""The simulated robot on pymunk: a disc moved in action steps through a room of static walls.

Pure module (no rclpy, no messages) so tests and in-process fast paths drive it directly. Each
action step sweeps the robot disc along the action's axis (or its heading) with pymunk's swept
segment query; the first wall or obstacle face it would cross stops it at contact, and a robot
already at contact does not move at all: the blocked coordinates stay bit-for-bit the same,
which is the qualitative behaviour "no change" GINKO learns (paper, section 2.2). A robot with a
heading also turns in place (``ginko_sim.heading``); a disc is never stopped by turning.

>>> from ginko_sim.world import load_world
>>> sim = Simulator(load_world('default'))
>>> sim.step('move_right').tolist()
[1.2, 1.0]
>>> for _ in range(10):
...     _ = sim.step('move_right')
>>> sim.configuration().tolist()  # stopped by obstacle A's left face at x = 3 - 0.25
[2.75, 1.0]
>>> sim = Simulator(load_world('diffdrive'))
>>> [sim.step('turn_left').tolist()[2] for _ in range(2)] == [math.pi / 8, math.pi / 4]
True
>>> sim.step('forward').tolist()  # 0.2 along pi/4
[1.1414213562373094, 1.1414213562373094, 0.7853981633974483]
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np
import pymunk

from ginko_sim.errors import InvalidConfigurationError, InvalidSettingError
from ginko_sim.heading import TurnGrid, wrap_angle
from ginko_sim.world import Action, Sensor, World

# Collision categories: queries see walls and obstacles, never the robot itself.
_WALL_CATEGORY = 0b01
_ROBOT_CATEGORY = 0b10
# A hit whose normal is this close to perpendicular to the motion is a graze (sliding along a
# face or past a corner at exactly the robot's radius), not a block. pymunk's normals of tangent
# hits carry noise of about 1e-8.
_GRAZE = 1e-5
# A hit normal this close to the motion axis is a face hit: the contact is then computed from
# the face's exact coordinate instead of the query's interpolated alpha.
_AXIS_ALIGNED = 1e-9
_DRAW_BLOCK = 1024
# Advances shorter than this count as none: a robot at contact stays exactly where it is.
_MIN_ADVANCE = 1e-9


class _Draws:
    """Random numbers drawn in blocks: one numpy call per block, not one per number.

    A scalar numpy draw costs about 2 us, more than the rest of a step; consuming a block in
    order keeps the sequence fixed for a seed.
    """

    __slots__ = ('_draw', '_buffer', '_next')

    def __init__(self, draw: Callable[[int], np.ndarray]) -> None:
        self._draw = draw
        self._buffer: list[float] = []
        self._next = 0

    def take(self) -> float:
        """The next number of the stream."""
        i = self._next
        if i == len(self._buffer):
            self._buffer = self._draw(_DRAW_BLOCK).tolist()
            i = 0
        self._next = i + 1
        return self._buffer[i]


class Simulator:
    """A world's robot and sensors; deterministic for a seed, stepped one action at a time.

    Args:
        world: The validated world to simulate.
        seed: Seed of the noise and slip generators; None: the world's seed.
        step_size: Distance of one action step; None: the world's.
        noise_scale: Multiplies every sensor's noise sigma (0 turns noise off).
    """

    def __init__(self, world: World, *, seed: int | None = None,
                 step_size: float | None = None, noise_scale: float = 1.0) -> None:
        step = world.step_size if step_size is None else float(step_size)
        if not (math.isfinite(step) and step > 0.0):
            raise InvalidSettingError(f'step_size must be a finite number > 0, got {step_size}')
        scale = float(noise_scale)
        if not (math.isfinite(scale) and scale >= 0.0):
            raise InvalidSettingError(
                f'noise_scale must be a finite number >= 0, got {noise_scale}')
        seed = world.seed if seed is None else seed
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InvalidSettingError(f'seed must be an integer >= 0, got {seed!r}')
        self._world = world
        self._step_size = step
        self._noise_scale = scale
        self._seed = int(seed)
        self._radius = world.robot_radius
        self._actions: tuple[Action, ...] = world.actions
        self._action_index = {a.name: i for i, a in enumerate(world.actions)}
        self._sensors: tuple[Sensor, ...] = world.sensors
        self._sensor_names = world.sensor_names
        self._x_index = next(i for i, s in enumerate(world.sensors)
                             if s.kind == 'position' and s.axis == 0)
        self._y_index = next(i for i, s in enumerate(world.sensors)
                             if s.kind == 'position' and s.axis == 1)
        self._simple = all(s.kind == 'position' for s in world.sensors)
        self._heading_index = next((i for i, s in enumerate(world.sensors)
                                    if s.kind == 'heading'), None)
        # The heading as a grid index and an offset (0.0 on the grid): ginko_sim.heading.
        self._grid = TurnGrid(world.turns_per_revolution)
        self._start_turn = self._turn_of(world.start_heading)
        self._turn: tuple[int, float] = self._start_turn
        self._noisy = [(i, s.noise_sigma * scale) for i, s in enumerate(world.sensors)
                       if s.noise_sigma * scale > 0.0]
        self._patches = tuple((p.rect.lower[0], p.rect.lower[1], p.rect.upper[0],
                               p.rect.upper[1], p.progress[0], p.progress[1], p.drift_sigma)
                              for p in world.slip_patches)
        self._build_space()
        self._pos = [0.0, 0.0]
        self._readings: list[float] = [0.0] * len(self._sensors)
        self._exact: list[float] = [0.0] * len(self._sensors)  # noise-free readings
        self._exact_at: list[float] = [math.nan, math.nan]  # where _exact was computed
        self._steps = 0
        self._seed_generators(self._seed)
        self.reset()

    # -- construction ---------------------------------------------------------------------

    def _build_space(self) -> None:
        """Static segments for the room's walls and every obstacle's faces, and the robot disc."""
        space = pymunk.Space()
        wall_filter = pymunk.ShapeFilter(categories=_WALL_CATEGORY)
        # Each segment's end points, kept as plain floats for exact contact coordinates.
        self._faces: dict[pymunk.Shape, tuple[float, float, float, float]] = {}
        rects = [self._world.room] + [o.rect for o in self._world.obstacles]
        for rect in rects:
            (x0, y0), (x1, y1) = rect.lower, rect.upper
            corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
            for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
                segment = pymunk.Segment(space.static_body, a, b, 0.0)
                segment.filter = wall_filter
                space.add(segment)
                self._faces[segment] = (a[0], a[1], b[0], b[1])
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        disc = pymunk.Circle(body, self._radius)
        disc.filter = pymunk.ShapeFilter(categories=_ROBOT_CATEGORY, mask=_WALL_CATEGORY)
        space.add(body, disc)
        self._space = space
        self._body = body
        self._disc = disc
        self._query_filter = pymunk.ShapeFilter(categories=_ROBOT_CATEGORY,
                                                mask=_WALL_CATEGORY)

    def _seed_generators(self, seed: int) -> None:
        """Independent streams, so turning noise on never changes where the robot goes."""
        progress, drift, sensing = (np.random.default_rng(s)
                                    for s in np.random.SeedSequence(seed).spawn(3))
        self._slip_uniform = _Draws(progress.random)
        self._slip_normal = _Draws(drift.standard_normal)
        self._sensor_normal = _Draws(sensing.standard_normal)

    # -- properties ------------------------------------------------------------------------

    @property
    def world(self) -> World:
        """The world simulated."""
        return self._world

    @property
    def step_size(self) -> float:
        """Distance of one action step in effect."""
        return self._step_size

    @property
    def seed(self) -> int:
        """Seed of the noise and slip generators."""
        return self._seed

    @property
    def noise_scale(self) -> float:
        """Factor applied to the world's sensor noise."""
        return self._noise_scale

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """Sensor names in configuration order."""
        return self._sensor_names

    @property
    def action_names(self) -> tuple[str, ...]:
        """Action names in world-file order."""
        return self._world.action_names

    @property
    def steps(self) -> int:
        """Action steps executed since construction (resets do not count)."""
        return self._steps

    @property
    def position(self) -> tuple[float, float]:
        """True (noise-free) position of the robot's centre."""
        return (self._pos[0], self._pos[1])

    @property
    def heading(self) -> float:
        """True (noise-free) heading in radians in [-pi, pi); 0 for a robot without one."""
        if self._heading_index is None:
            return 0.0
        k, offset = self._turn
        angle = self._grid.angle(k)
        return angle if offset == 0.0 else wrap_angle(offset + angle)

    @property
    def pose(self) -> tuple[float, float, float]:
        """Position and heading, ``(x, y, heading)``."""
        return (self._pos[0], self._pos[1], self.heading)

    @property
    def space(self) -> pymunk.Space:
        """The pymunk space: walls and obstacles as static segments, the robot as a disc."""
        return self._space

    @property
    def body(self) -> pymunk.Body:
        """The robot's kinematic body, kept at the robot's position after every step."""
        return self._body

    # -- API -------------------------------------------------------------------------------

    def action_index(self, action: str) -> int:
        """Index of an action for :meth:`step_index`; raises UndefinedActionError."""
        index = self._action_index.get(action)
        if index is None:
            self._world.action(action)  # raises with the list of known actions
        return index  # type: ignore[return-value]

    def configuration(self) -> np.ndarray:
        """The current sensor readings (the last step's or reset's, noise included)."""
        return np.array(self._readings)

    def readings(self) -> list[float]:
        """The current sensor readings as a new list of floats (no numpy)."""
        return list(self._readings)

    def reset(self, configuration: Sequence[float] | None = None) -> np.ndarray:
        """Put the robot at a configuration, or at the world's start when None.

        ``configuration`` is either a position ``(x, y)`` or a full configuration with one value
        per sensor; the robot's position comes from its position sensors, its heading from its
        heading sensor (any angle, read as its wrap into [-pi, pi); a position alone keeps the
        world's start heading), and every other reading (range sensors) follows from that.
        Raises InvalidConfigurationError for NaN or infinite values, a wrong length, or a robot
        outside the room or inside an obstacle.
        """
        turn = self._start_turn
        if configuration is None:
            x, y = self._world.start
        else:
            x, y = self._position_of(configuration)
            self._world.check_position((x, y))
            if self._heading_index is not None and len(configuration) == len(self._sensors):
                turn = self._turn_of(float(configuration[self._heading_index]))
        self._turn = turn
        self._set_position(x, y)
        self._read()
        return np.array(self._readings)

    def step(self, action: str) -> np.ndarray:
        """Execute one action step; returns the new configuration."""
        self.step_index(self.action_index(action))
        return np.array(self._readings)

    def step_index(self, index: int) -> list[float]:
        """Execute one step of the action with this index: the allocation-free fast path.

        Returns the simulator's own readings list, overwritten by the next step or reset: copy
        it to keep it.
        """
        action = self._actions[index]
        if action.kind != 'axis':
            return self._step_turning_robot(action)
        axis = action.axis
        assert axis is not None  # an 'axis' action has one
        sign = action.sign
        distance = self._step_size
        drift = 0.0
        if self._patches:
            distance, drift = self._slip(distance)
        if distance > 0.0:
            self._advance(axis, sign, distance)
        if drift != 0.0:
            self._advance(1 - axis, 1 if drift > 0.0 else -1, abs(drift))
        pos = self._pos
        # Keep pymunk's view exact: the body where the robot is, its disc's bounding box too.
        self._body.position = (pos[0], pos[1])
        self._space.reindex_shapes_for_body(self._body)
        self._steps += 1
        if self._simple and not self._noisy:
            readings = self._readings
            readings[self._x_index] = pos[0]
            readings[self._y_index] = pos[1]
            return readings
        return self._read()

    def drive(self, linear_x: float, linear_y: float, angular_z: float, dt: float) -> list[float]:
        """Move for ``dt`` s at a commanded velocity (``/cmd_vel`` of the standard interfaces).

        A robot with a heading moves ``linear_x * dt`` along its heading (``linear_y`` is
        ignored: a disc that turns does not move sideways) and turns by ``angular_z * dt``; a
        robot without one moves ``linear_x * dt`` along x, then ``linear_y * dt`` along y
        (``angular_z`` is ignored). Walls and obstacles stop it at contact exactly as they stop
        the discrete steps, and a slip patch scales the motion started in it as it scales a
        step (its sideways drift in proportion to the distance over a step). Returns the
        readings list, as :meth:`step_index` does.
        """
        for name, value in (('linear_x', linear_x), ('linear_y', linear_y),
                            ('angular_z', angular_z), ('dt', dt)):
            if not math.isfinite(value):
                raise InvalidSettingError(f'{name} must be finite, got {value}')
        if self._heading_index is not None:
            if angular_z != 0.0:
                self._turn = self._turn_of(self.heading + angular_z * dt)
                self._body.angle = self.heading
            moves: list[tuple[float, int | None]] = [(linear_x * dt, None)]
        else:
            moves = [(linear_x * dt, 0), (linear_y * dt, 1)]
        for distance, axis in moves:
            if distance == 0.0:
                continue
            sign = 1 if distance > 0.0 else -1
            length, drift = abs(distance), 0.0
            if self._patches:
                length, drift = self._slip(length)
                drift *= abs(distance) / self._step_size
            if axis is None:
                heading = self.heading
                dx, dy = math.cos(heading) * sign, math.sin(heading) * sign
                if length > 0.0:
                    self._translate(dx, dy, length)
                if drift != 0.0:
                    side = 1.0 if drift > 0.0 else -1.0
                    self._translate(-dy * side, dx * side, abs(drift))
            else:
                if length > 0.0:
                    self._advance(axis, sign, length)
                if drift != 0.0:
                    self._advance(1 - axis, 1 if drift > 0.0 else -1, abs(drift))
        self._body.position = (self._pos[0], self._pos[1])
        self._space.reindex_shapes_for_body(self._body)
        return self._read()

    def scan(self, angles: Sequence[float], range_max: float) -> list[float]:
        """Distances from the robot's centre along rays at ``angles`` (radians from its heading,
        counter-clockwise) to the first wall or obstacle face; ``inf`` beyond ``range_max``.

        What a laser scanner at the robot's centre measures (``sensor_msgs/LaserScan`` of the
        standard interfaces): never less than the robot's radius, since the disc never overlaps
        a wall.
        """
        x, y = self._pos
        heading = self.heading
        out = []
        for angle in angles:
            a = heading + angle
            end = (x + range_max * math.cos(a), y + range_max * math.sin(a))
            hit = self._space.segment_query_first((x, y), end, 0.0, self._query_filter)
            out.append(math.inf if hit is None else hit.alpha * range_max)
        return out

    # -- internals -------------------------------------------------------------------------

    def _position_of(self, configuration: Sequence[float]) -> tuple[float, float]:
        """The (x, y) a reset configuration asks for, after checking its shape and values."""
        try:
            values = np.asarray(configuration, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidConfigurationError(
                f'configuration must be a sequence of numbers, got {configuration!r}') from err
        n = len(self._sensors)
        if values.ndim != 1 or values.shape[0] not in (2, n):
            expected = '2 (x, y)' if n == 2 else f'2 (x, y) or {n} {list(self._sensor_names)}'
            raise InvalidConfigurationError(
                f'configuration must have {expected} values, got shape {values.shape}')
        full = values.shape[0] == n  # one value per sensor, in sensor order
        names = self._sensor_names if full else ('x', 'y')
        for name, value in zip(names, values.tolist(), strict=True):
            if not math.isfinite(value):
                raise InvalidConfigurationError(
                    f'configuration value of sensor {name!r} must be finite, got {value}')
        if full:
            return float(values[self._x_index]), float(values[self._y_index])
        return float(values[0]), float(values[1])

    def _set_position(self, x: float, y: float) -> None:
        self._pos[0] = x
        self._pos[1] = y
        self._body.position = (x, y)
        self._body.angle = self.heading
        self._space.reindex_shapes_for_body(self._body)

    def _turn_of(self, heading: float) -> tuple[int, float]:
        """The grid index and offset of a heading: (k, 0.0) on the grid (within SNAP)."""
        k = self._grid.snap(heading)
        return (k, 0.0) if k is not None else (0, wrap_angle(heading))

    def _step_turning_robot(self, action: Action) -> list[float]:
        """One step of a ``rotate`` or ``heading`` action (the world's robot has a heading)."""
        if action.kind == 'rotate':
            k, offset = self._turn
            self._turn = ((k + action.sign) % self._grid.n, offset)
            self._body.angle = self.heading
        else:
            k, offset = self._turn
            if offset == 0.0:
                dx, dy = self._grid.direction(k)  # exact on the axes
            else:
                heading = self.heading
                dx, dy = math.cos(heading), math.sin(heading)
            dx, dy = dx * action.sign, dy * action.sign
            distance, drift = (self._slip(self._step_size) if self._patches
                               else (self._step_size, 0.0))
            if distance > 0.0:
                self._translate(dx, dy, distance)
            if drift != 0.0:  # sideways: to the left of the motion for a positive drift
                side = 1.0 if drift > 0.0 else -1.0
                self._translate(-dy * side, dx * side, abs(drift))
            self._body.position = (self._pos[0], self._pos[1])
            self._space.reindex_shapes_for_body(self._body)
        self._steps += 1
        return self._read()

    def _slip(self, distance: float) -> tuple[float, float]:
        """Progress and sideways drift of a step started in a slip patch (first one wins)."""
        x, y = self._pos
        for x0, y0, x1, y1, low, high, drift_sigma in self._patches:
            if x0 <= x <= x1 and y0 <= y <= y1:
                factor = low if low == high else low + (high - low) * self._slip_uniform.take()
                drift = drift_sigma * self._slip_normal.take() if drift_sigma > 0.0 else 0.0
                return distance * factor, drift
        return distance, 0.0

    def _advance(self, axis: int, sign: int, distance: float) -> None:
        """Sweep the disc ``distance`` along an axis; stop at the first blocking contact."""
        pos = self._pos
        start = (pos[0], pos[1])
        coord = pos[axis]
        target = coord + sign * distance
        end = (target, pos[1]) if axis == 0 else (pos[0], target)
        hits = self._space.segment_query(start, end, self._radius, self._query_filter)
        if not hits:
            pos[axis] = target
            return
        best = None
        best_alpha = math.inf
        for hit in hits:
            # Block only what the robot runs into: normal against the motion.
            if hit.normal[axis] * sign < -_GRAZE and hit.alpha < best_alpha:
                best = hit
                best_alpha = hit.alpha
        if best is None:
            pos[axis] = target
            return
        contact = self._contact(best, axis, sign, coord, distance)
        advance = (contact - coord) * sign
        if advance < _MIN_ADVANCE:
            return  # already at contact: the blocked coordinate does not change at all
        if advance < distance:
            pos[axis] = contact
        else:
            pos[axis] = target

    def _translate(self, dx: float, dy: float, distance: float) -> None:
        """Sweep the disc ``distance`` along the unit vector (dx, dy); stop at first contact.

        :meth:`_advance` along any direction: a face stops the disc at the face's exact
        coordinate (the other coordinate follows along the line of motion), a corner where
        pymunk's query says; a disc already at contact with what it moves into does not move.
        """
        pos = self._pos
        x0, y0 = pos[0], pos[1]
        start = (x0, y0)
        target = (x0 + dx * distance, y0 + dy * distance)
        travel = distance  # along (dx, dy) to the first blocking contact
        face: tuple[int, float] | None = None  # (axis, centre coordinate) of a face contact
        for hit in self._space.segment_query(start, target, self._radius, self._query_filter):
            nx, ny = hit.normal
            axis = 0 if abs(ny) < _AXIS_ALIGNED else 1 if abs(nx) < _AXIS_ALIGNED else None
            if axis is None:  # a corner
                if nx * dx + ny * dy >= -_GRAZE:
                    continue
                advance, contact = hit.alpha * distance, None
            else:  # a face (or a corner head-on): its normal is exactly the axis
                outward = 1.0 if hit.normal[axis] > 0.0 else -1.0
                along = dx if axis == 0 else dy
                if along * outward >= 0.0:
                    continue  # along the face or away from it
                contact = self._face_coordinate(hit, axis) + outward * self._radius
                advance = (contact - start[axis]) / along
            if advance < travel:
                travel = advance
                face = None if contact is None or axis is None else (axis, contact)
        if travel < _MIN_ADVANCE:
            return  # already at contact: nothing changes at all
        if travel >= distance:
            pos[0], pos[1] = target
            return
        pos[0], pos[1] = x0 + dx * travel, y0 + dy * travel
        if face is not None:
            pos[face[0]] = face[1]

    def _contact(self, hit: pymunk.SegmentQueryInfo, axis: int, sign: int, coord: float,
                 distance: float) -> float:
        """Coordinate along ``axis`` at which the disc touches what the query hit."""
        if abs(hit.normal[1 - axis]) < _AXIS_ALIGNED:
            face = self._face_coordinate(hit, axis)
            return face - sign * self._radius
        return coord + sign * distance * hit.alpha  # a corner: where pymunk says

    def _face_coordinate(self, hit: pymunk.SegmentQueryInfo, axis: int) -> float:
        """Exact coordinate along ``axis`` of the face (or segment end) a hit along ``axis``
        touched: a disc query's or a range sensor's ray.

        The hit's normal points from the segment to the robot, so the robot meets the
        segment's extreme on that side (a face across the motion has one coordinate).
        """
        ax, ay, bx, by = self._faces[hit.shape]
        a, b = (ax, bx) if axis == 0 else (ay, by)
        return max(a, b) if hit.normal[axis] > 0.0 else min(a, b)

    def _read(self) -> list[float]:
        """Compute every sensor's reading at the current position, noise included."""
        pos = self._pos
        exact = self._exact
        if pos != self._exact_at:
            # Ray queries only when the robot moved: a blocked step reads what it read before.
            for i, sensor in enumerate(self._sensors):
                if sensor.kind == 'position':
                    exact[i] = pos[sensor.axis]  # type: ignore[index]  # has an axis
                elif sensor.kind == 'range':
                    exact[i] = self._range(sensor)
            self._exact_at = [pos[0], pos[1]]
        if self._heading_index is not None:
            exact[self._heading_index] = self.heading
        readings = self._readings
        readings[:] = exact
        if self._noisy:
            take = self._sensor_normal.take
            for i, sigma in self._noisy:
                value = readings[i] + sigma * take()
                sensor = self._sensors[i]
                if sensor.kind == 'range':
                    value = min(max(value, 0.0), sensor.max_range)
                elif sensor.kind == 'heading':
                    value = wrap_angle(value)
                readings[i] = value
        return readings

    def _range(self, sensor: Sensor) -> float:
        """Free distance from the robot's edge along the sensor's ray, clipped to its range."""
        pos = self._pos
        start = (pos[0], pos[1])
        length = sensor.max_range + self._radius
        if sensor.axis == 0:
            end = (pos[0] + sensor.sign * length, pos[1])
        else:
            end = (pos[0], pos[1] + sensor.sign * length)
        hit = self._space.segment_query_first(start, end, 0.0, self._query_filter)
        if hit is None:
            return sensor.max_range
        axis = sensor.axis
        assert axis is not None  # a range sensor has one
        face = self._face_coordinate(hit, axis)
        free = (face - pos[axis]) * sensor.sign - self._radius
        return min(max(free, 0.0), sensor.max_range)
