"""The simulator: offline runs that return a table, and a closed-loop step API.

``Simulator.run()`` integrates a whole scenario and returns a
:class:`~plant.sim_result.SimResult`. ``Simulator.step(currents)`` advances one
output period (10 ms at 100 Hz) with the given damper currents and returns the
sensor and truth values at its end: this is what the plant's CAN node and an
in-process ECU loop call. Both paths run the same numba kernel, so the same
inputs give bit-identical outputs, whether in one call or in many.

With a closed-loop driver (lane keeping, a path to follow, or a speed profile) the
driver acts between output periods: it reads the state at the start of each period
and sets that period's steering ramp and target speed (:class:`~plant.lane_keeper.InLoopDriver`).
The kernel then advances one period per call, in ``run()`` as in ``step()``, so the
two stay bit-identical. Open-loop constant-speed runs keep integrating whole chunks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from plant import layout as L
from plant.drivable import check_drivable
from plant.errors import ScenarioError
from plant.kernel import ROAD_GRID, ROAD_POSTS, _road_lookup, integrate
from plant.lane_keeper import InLoopDriver
from plant.linear_model import settled_on
from plant.param_pack import pack_parameters
from plant.road_window import RoadWindow
from plant.roads.grid import RoadGrid
from plant.roads.lazy import LazyRoad
from plant.scenario import PostRigInput, Scenario, SimConfig
from plant.sensor_errors import SensorErrors
from plant.sim_result import SimResult
from plant.tyre_envelope import effective_road
from plant.vehicle_params import VehicleParams

_ROAD_MARGIN_M = 1.0
MAX_BODY_ANGLE_RAD = 0.5
"""Roll or pitch beyond this (29 deg) is a roll-over or a crash the small-angle model does not have."""


class Simulator:
    """A vehicle on a road (or a four-post rig) under one scenario."""

    def __init__(self, road: RoadGrid | LazyRoad | PostRigInput, scenario: Scenario | None = None,
                 vehicle: VehicleParams | None = None, config: SimConfig | None = None,
                 sensor_errors: SensorErrors | None = None, endless: bool = False, road_window_m: float = 40.0) -> None:
        if isinstance(road, LazyRoad) and endless:  # a lap wraps inside the kernel: it needs the whole road
            road = road.materialize()
        self.road = road
        self.road_window: RoadWindow | None = None
        """The effective road around the car, for a :class:`LazyRoad` (``road_window_m`` long)."""
        self.scenario = scenario or Scenario()
        self.vehicle = vehicle or VehicleParams()
        self.vehicle.validate()
        self.config = config or SimConfig()
        self.sensor_errors = sensor_errors
        sc = self.scenario
        if isinstance(road, PostRigInput):
            if sc.speed_kmh != 0 or not sc.speed_profile.is_constant:
                raise ScenarioError("a four-post rig holds the car still: use speed 0")
            if sc.steering.closed_loop:
                raise ScenarioError("a four-post rig has no path to follow: use open-loop steering")
            self._road_mode = ROAD_POSTS
            self._zg = np.zeros((2, 2))
            self._sg = np.zeros((2, 2))
            self._geo = np.array([0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        else:
            self._road_mode = ROAD_GRID
            vp = self.vehicle
            if isinstance(road, LazyRoad):
                self.road_window = RoadWindow(road, vp.cam_half_length_m, vp.wheel_radius_m, vp.cam_spacing_m,
                                              window_m=road_window_m)
                self._zg, self._sg = self.road_window.height, self.road_window.slope  # views; _cover renews them
                # the farthest wheel from the CoG, whatever the heading, plus the cam's reach
                self._reach_m = math.hypot(max(vp.cog_to_front_m, vp.cog_to_rear_m),
                                           0.5 * max(vp.track_front_m, vp.track_rear_m)) + vp.cam_half_length_m + 1.0
            else:
                self._zg, self._sg = effective_road(road, vp.cam_half_length_m, vp.wheel_radius_m,
                                                    vp.cam_spacing_m)
                check_drivable(road, self._zg, self._sg, vp.track_front_m)
            wrap_start, wrap_length = 0.0, 0.0
            if endless:
                # laps over the profile after the lead-in, ending a cam's reach before the grid does
                wrap_start = road.x0_m + road.lead_in_m + vp.wheelbase_m
                wrap_length = road.x_end_m - 2.0 * vp.cam_half_length_m - 1.0 - wrap_start
                if road.period_m > 0:  # a repeated patch: lap whole periods, so the lap has no step
                    wrap_length = road.period_m * math.floor(wrap_length / road.period_m)
                if wrap_length <= 10.0:
                    raise ScenarioError(f"road '{road.name}' is too short for an endless run")
            else:
                self._check_road_length(road)
            self._geo = np.array([road.x0_m, road.dx_m, road.y0_m, road.dy_m, wrap_start, wrap_length, 0.0])
        self._P, self._C = pack_parameters(
            self.vehicle, passive=sc.damper_mode == "passive", target_speed_mps=sc.speed_mps,
            drive_on=sc.speed_kmh > 0 or not sc.speed_profile.is_constant, kp_per_s=sc.speed_controller.kp_per_s,
            ki_per_s2=sc.speed_controller.ki_per_s2)
        self.fail_safe_current_a = self.vehicle.passive_equivalent_current_a
        self._driver: InLoopDriver | None = None
        if sc.steering.closed_loop or not sc.speed_profile.is_constant:
            self._driver = InLoopDriver(sc.steering.path() if sc.steering.closed_loop else None,
                                        sc.steering.lane_keeper, sc.speed_profile, self.vehicle)
        self.reset()

    # ------------------------------------------------------------------ setup
    def _check_road_length(self, road: RoadGrid) -> None:
        sc, vp = self.scenario, self.vehicle
        needed = sc.start_x_m + vp.wheelbase_m + sc.max_speed_kmh / 3.6 * sc.duration_s * 1.02 + _ROAD_MARGIN_M
        if sc.start_x_m < road.x0_m:
            raise ScenarioError(f"road '{road.name}' starts at x = {road.x0_m:g} m, after the car's start position")
        if needed > road.x_end_m:
            raise ScenarioError(
                f"road '{road.name}' ends at {road.x_end_m:.1f} m but {sc.duration_s:g} s at {sc.max_speed_kmh:g} km/h "
                f"needs {needed:.1f} m: shorten the duration or use a longer road")

    def initial_state(self) -> np.ndarray:
        """At the target speed, wheels rolling freely, valves at the initial current, and settled: body and
        wheels in static equilibrium on the road under the tyres (ride height on a flat start), so a road
        that does not start at z = 0 gives no jolt at t = 0."""
        vp, sc = self.vehicle, self.scenario
        x = np.zeros(L.N_STATE)
        x[L.S_X] = sc.start_x_m + vp.cog_to_rear_m
        x[L.S_U] = sc.speed_mps
        defl0 = self._C[L.C_DEFL0]
        x[L.S_OM:L.S_OM + 4] = sc.speed_mps / (vp.wheel_radius_m - defl0 / 3.0)
        i0 = self.fail_safe_current_a if sc.initial_current_a is None else sc.initial_current_a
        x[L.S_I:L.S_I + 4] = i0
        if self._road_mode == ROAD_GRID:
            x[L.S_Z], x[L.S_PHI], x[L.S_TH], *zu = settled_on(vp, self._start_heights(x))
            x[L.S_ZU:L.S_ZU + 4] = zu
        return x

    def _cover(self, x: np.ndarray, n_out: int) -> None:
        """Move the road window so that it holds every wheel for the next ``n_out`` periods."""
        w = self.road_window
        if w is None:
            return
        reach = self._reach_m + n_out * self.config.dt_output_s * (abs(x[L.S_U]) + abs(x[L.S_V]) + 5.0)
        x0, dx = self._geo[0], self._geo[1]
        if w.ensure(math.floor((x[L.S_X] - reach - x0) / dx), math.ceil((x[L.S_X] + reach - x0) / dx) + 2):
            self._zg, self._sg, self._geo[6] = w.height, w.slope, float(w.start)
            check_drivable(w.road, w.height, w.slope, self.vehicle.track_front_m, row0=w.start)

    def warm_up(self) -> None:
        """Run the kernel once on copies (nothing kept): a real-time plant's first step then does not pay for
        numba loading the kernel from its cache (8.6 ms, four 500 Hz cycles; a later step takes 0.1 ms)."""
        self._cover(self.state, 1)  # the road the first step covers (it would move the window the same way)
        steer, rate, posts = self._inputs(self._step_index, n_sub := self.config.substeps)
        integrate(self.state.copy(), self._P.copy(), self._C, self._zg, self._sg, self._geo.copy(), self._road_mode,
                  posts, steer, rate, self._icmd.copy(), self.config.dt_internal_s, n_sub,
                  np.empty((1, L.N_CHANNEL)), self.contact_losses.copy())

    def prefetch_road(self, budget_s: float = math.inf) -> bool:
        """The next tile of a lazy road's window ahead of the car, if ``budget_s`` [s] allows (RoadWindow.prefetch):
        the real-time plant's idle work, so that no step computes road. False if nothing was done."""
        return self.road_window is not None and self.road_window.prefetch(budget_s)

    def _periods_per_window(self) -> int:
        """How many output periods one kernel call may cover so that the car stays inside the window."""
        w = self.road_window
        if w is None:
            return 1 << 30
        half = 0.5 * (w.rows_n - 8) * self._geo[1] - self._reach_m  # 8 rows: the rounding at both ends
        return max(1, int(half / (self.config.dt_output_s * (abs(self.state[L.S_U]) + abs(self.state[L.S_V]) + 5.0))))

    def _start_heights(self, x: np.ndarray) -> np.ndarray:
        """Effective road height [m] under each wheel at the start (the kernel's own lookup)."""
        self._cover(x, 0)
        return np.array([_road_lookup(self._zg, self._sg, self._geo, x[L.S_X] + self._C[L.C_XV, i],
                                      x[L.S_Y] + self._C[L.C_Y, i])[0] for i in range(4)])

    def reset(self, state: np.ndarray | None = None) -> None:
        """Back to t = 0 (or to a given state at t = 0)."""
        self.state = self.initial_state() if state is None else np.array(state, dtype=np.float64)
        self.time_s = 0.0
        self._step_index = 0
        self.contact_losses = np.zeros(4, dtype=np.int64)
        self._icmd = self.state[L.S_I:L.S_I + 4].copy()
        self._rng = self.sensor_errors.generator() if self.sensor_errors else None
        if self._driver is not None:
            self._driver.reset()

    # ------------------------------------------------------------------ inputs
    def _inputs(self, first_step: int, n_steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = (first_step + np.arange(n_steps + 1)) * self.config.dt_internal_s
        if self.scenario.steering.closed_loop:  # the in-loop driver sets it, period by period
            steer, rate = np.zeros_like(t), np.zeros_like(t)
        else:
            steer, rate = self.scenario.steering.angle_and_rate(t)
        if self._road_mode == ROAD_POSTS:
            assert isinstance(self.road, PostRigInput)
            posts = self.road.sample(t)
        else:
            posts = np.zeros((4, n_steps + 1))
        return steer, rate, posts

    def _advance(self, n_out: int, currents_a: np.ndarray) -> np.ndarray:
        if self._driver is not None:  # the driver acts between periods: one period per kernel call
            return np.concatenate([self._advance_driven(currents_a, self._driver) for _ in range(n_out)])
        steer, rate, posts = self._inputs(self._step_index, n_out * self.config.substeps)
        return self._integrate(n_out, currents_a, steer, rate, posts)

    def _advance_driven(self, currents_a: np.ndarray, driver: InLoopDriver) -> np.ndarray:
        n_sub, period = self.config.substeps, self.config.dt_output_s
        steer, rate, posts = self._inputs(self._step_index, n_sub)
        if driver.path is not None:
            steer, rate = driver.steering(self.state, n_sub, period)
        target = driver.speed_target(self.time_s + 0.5 * period)
        if target is not None:
            self._P[L.P_VTARGET], self._P[L.P_AFF] = target
        return self._integrate(1, currents_a, steer, rate, posts)

    def _integrate(self, n_out: int, currents_a: np.ndarray, steer: np.ndarray, rate: np.ndarray,
                   posts: np.ndarray) -> np.ndarray:
        if n_out > (n_max := self._periods_per_window()):  # a long chunk on a windowed road: in parts
            first = [k * self.config.substeps for k in range(0, n_out, n_max)]  # internal step of each part
            return np.concatenate([self._integrate(min(n_max, n_out - k), currents_a, steer[i:], rate[i:],
                                                   posts[:, i:]) for k, i in zip(range(0, n_out, n_max), first,
                                                                                  strict=True)])
        self._cover(self.state, n_out)
        n_sub = self.config.substeps
        out = np.empty((n_out, L.N_CHANNEL))
        integrate(self.state, self._P, self._C, self._zg, self._sg, self._geo, self._road_mode, posts, steer, rate,
                  currents_a, self.config.dt_internal_s, n_sub, out, self.contact_losses)
        self._step_index += n_out * n_sub
        self.time_s = self._step_index * self.config.dt_internal_s
        s = self.state
        if not (np.isfinite(s).all() and abs(s[L.S_PHI]) < MAX_BODY_ANGLE_RAD and abs(s[L.S_TH]) < MAX_BODY_ANGLE_RAD):
            raise ScenarioError(f"the vehicle left the model's range by t = {self.time_s:.2f} s (roll "
                                f"{s[L.S_PHI]:.2g} rad, pitch {s[L.S_TH]:.2g} rad): the road or the manoeuvre is "
                                "beyond what this car can drive at this speed")
        if self.sensor_errors is not None and self._rng is not None:
            self.sensor_errors.apply(out, self._rng)
        return out

    def _currents(self, currents_a: Sequence[float] | np.ndarray | None) -> np.ndarray:
        if currents_a is None:
            return self._icmd
        c = np.asarray(currents_a, dtype=np.float64)
        if c.shape != (4,) or not np.all(np.isfinite(c)):
            raise ScenarioError(f"damper currents must be four finite numbers (FL, FR, RL, RR), got {currents_a!r}")
        dm = self.vehicle.damper
        self._icmd = np.clip(c, dm.current_min_a, dm.current_max_a)
        return self._icmd

    # ------------------------------------------------------------------ API
    @property
    def current_range_a(self) -> tuple[float, float]:
        """The valve currents the dampers accept [A]; a command outside is clipped (and counted by the node)."""
        return self.vehicle.damper.current_min_a, self.vehicle.damper.current_max_a

    def step(self, currents_a: Sequence[float] | np.ndarray | None = None) -> np.ndarray:
        """Advance one output period with these valve currents [A] (held from before if None).

        Returns one row of :data:`plant.layout.CHANNELS` at the end of the period
        (index it with ``plant.layout.CH``). Currents outside the damper's range are
        clamped: the valve driver cannot deliver more. In passive mode they are ignored.
        """
        return self._advance(1, self._currents(currents_a))[0]

    def run(self, progress: bool = False, chunk_s: float = 1.0) -> SimResult:
        """Integrate the whole scenario from t = 0 and return the table."""
        self.reset()
        n_total = round(self.scenario.duration_s * self.config.output_rate_hz)
        chunk = max(1, round(chunk_s * self.config.output_rate_hz))
        rows = []
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=round(self.scenario.duration_s, 2), unit="s", desc="simulating", leave=False)
        try:
            done = 0
            while done < n_total:
                n = min(chunk, n_total - done)
                rows.append(self._advance(n, self._icmd))
                done += n
                if bar is not None:
                    bar.update(n / self.config.output_rate_hz)
        finally:
            if bar is not None:
                bar.close()
        data = np.concatenate(rows) if rows else np.empty((0, L.N_CHANNEL))
        return SimResult.from_rows(data, self.config.dt_output_s, self.describe())

    def describe(self) -> dict[str, object]:
        """What this run is (goes into result metadata)."""
        sc = self.scenario
        return {
            "road": getattr(self.road, "name", "post-rig"),
            "road_description": getattr(self.road, "description", ""),
            "speed_kmh": sc.speed_kmh, "duration_s": sc.duration_s, "steering": sc.steering.kind,
            "closed_loop_steering": sc.steering.closed_loop, "speed_profile": sc.speed_profile.name,
            "damper_mode": sc.damper_mode, "internal_rate_hz": self.config.internal_rate_hz,
            "output_rate_hz": self.config.output_rate_hz,
            "contact_losses": [int(v) for v in self.contact_losses],
            "lead_in_m": getattr(self.road, "lead_in_m", 0.0),
        }
