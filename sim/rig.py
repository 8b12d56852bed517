"""The simulated vehicle as the controller sees it: plant + transport delays + sensor model.

Shared by the simulator process (sim/server.py) and the in-process loop (rctfc/closed_loop.py), so both
apply the same delays to the same physics. Time is sim time, in physics steps of the scenario:

- controller -> rotors: a command handed to `command()` at t_k reaches the rotors at t_k + actuator delay
  (`transport.actuator_delay_s`), switched at the physics step where it lands (exact: the delay must be a
  whole number of physics steps). Disarming (None) acts at once: the autopilot cuts its own motors.
- sensors -> controller: `measure()` at t_k reports the state of t_k - (sensor delay + sensor latency),
  through the sensor model (noise, bias, random walk, velocity estimate). Before the start it reports
  the initial state. The time stamp stays t_k (lockstep matches commands by it).
With both delays zero this is exactly the loop without a rig: command applied over [t_k, t_k+1).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

from rctfc.quat import Vec3
from rctfc.types import VehicleState


class DelayLine:
    """A fixed delay of n samples: push(x) returns the value pushed n calls earlier (`fill` for the
    first n calls after reset(fill)). n = 0 passes x through."""

    def __init__(self, n: int, fill: Any = None) -> None:
        if n < 0:
            raise ValueError(f"delay must be >= 0 samples, got {n}")
        self.n = int(n)
        self.reset(fill)

    def reset(self, fill: Any = None) -> None:
        self._q: deque[Any] = deque([fill] * self.n)

    def push(self, x: Any) -> Any:
        if self.n == 0:
            return x
        q = self._q
        q.append(x)
        return q.popleft()


def delay_steps(delay_s: float, physics_rate_hz: int) -> int:
    """Whole physics steps of a delay (ValueError if it is not a whole number of steps, within 1e-6)."""
    n = delay_s * physics_rate_hz
    k = round(n)
    if abs(n - k) > 1e-6:
        raise ValueError(f"delay {delay_s:g} s is not a whole number of physics steps (1/{physics_rate_hz} s)")
    return int(k)


class Rig:
    """plant, sensors from the scenario; command(c) once per control period, advance(), measure()."""

    def __init__(self, scenario: Any, seed: int | None = None, control_rate_hz: int | None = None) -> None:
        self.plant = scenario.make_plant(seed)
        self.sensors = scenario.make_sensors(seed, control_rate_hz)
        phys = scenario.physics_rate_hz
        self._act = DelayLine(delay_steps(scenario.actuator_delay_s, phys))
        self._sense = DelayLine(delay_steps(scenario.sensor_delay_s + scenario.sensors.latency_s, phys))
        self._pending: tuple[float, ...] | None = None
        self._seen: tuple[VehicleState, Vec3] = (self.plant.vehicle_state(), self.plant.accel_ned)
        self._sense.reset(self._seen)  # before the start the sensors report the initial state

    @property
    def delayed(self) -> bool:
        return self._act.n > 0 or self._sense.n > 0

    def command(self, c: tuple[float, ...] | None) -> None:
        """The command computed now (None = disarmed: rotors stop at once, commands in flight are lost)."""
        self._pending = c
        if c is None:
            self._act.reset()
            self.plant.command_rotors(None)

    def advance(self, substeps: int, dt_s: float, inner: Callable[[Any, float], Any] | None = None) -> None:
        """substeps physics steps of dt_s, switching the rotor command where its delay ends.

        inner: the autopilot's inner loops (sim/input_stage.py). The command is then a setpoint; where
        its delay ends, inner(setpoint, dt_s) gives the rotor commands for every physics step (None:
        keep the rotors as they are)."""
        plant, c = self.plant, self._pending
        for _ in range(substeps):
            if c is not None:
                applied = self._act.push(c)
                if inner is not None:
                    applied = inner(applied, dt_s)
                elif not isinstance(applied, tuple):  # a setpoint still in flight after the inner loops stopped
                    applied = None
                if applied is not None:
                    plant.command_rotors(applied)
            plant.step(dt_s)
            if self._sense.n:
                self._seen = self._sense.push((plant.vehicle_state(), plant.accel_ned))

    def measure(self) -> VehicleState:
        """The reported state now: the delayed true state through the sensor model, stamped now."""
        plant = self.plant
        if self._sense.n:
            s, acc = self._seen
            s = VehicleState(plant.t_s, s.pos_ned_m, s.vel_ned_m_s, s.quat, s.omega_frd_rad_s)
        else:
            s, acc = plant.vehicle_state(), plant.accel_ned
        return self.sensors.measure(s, acc)
