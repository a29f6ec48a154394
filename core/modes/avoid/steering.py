"""Reference models after VFH (thesis §6.1.3): heading 3rd order, surge 2nd order, each switchable.

VFH's course comes in steps of whole sectors; fed straight to the controller they are the
heading steps that "hammer" the thrusters in the full-scale runs (§6.3, Figs 6.18–6.25). The
heading model (3.7) turns them into ψ_d, ψ̇_d, ψ̈_d; the surge model (3.10) does the same for the
speed of (5.30). Both saturate at the vehicle limits (Table 4.1), as DP's reference does; the
heading always goes the short way round. Switched off, the output is the step itself with zero
derivatives — the thesis's full-scale configuration (§6.2.1).
"""

from __future__ import annotations

from core.angles import wrap_pi
from core.reference import SecondOrderReference, ThirdOrderReference, clamp


class HeadingModel:
    __slots__ = ("ref", "enabled", "psi", "r", "a")

    def __init__(self) -> None:
        self.ref = ThirdOrderReference()
        self.enabled = True
        self.psi = self.r = self.a = 0.0

    def configure(self, enabled: bool, omega: float, zeta: float, h: float) -> None:
        self.enabled = enabled
        self.ref.configure(omega, zeta, h)

    def reset(self, psi: float, r: float = 0.0, a: float = 0.0) -> None:
        """Bumpless start from the heading reference (or the vehicle's heading) in use before."""
        self.ref.reset(psi, r, a)
        self.psi, self.r, self.a = wrap_pi(psi), r, a

    def step(self, command: float, h: float, turn_rate: float, accel: float) -> None:
        """One step towards the course ``command`` (rad): (3.7), then |ψ̇_d| ≤ turn rate, |ψ̈_d| ≤ accel."""
        if not self.enabled:
            self.reset(command)            # the step input; a later switch-on starts from here
            return
        ref = self.ref
        ref.step(ref.x + wrap_pi(command - ref.x), h)     # target unwrapped next to the state
        ref.v = clamp(ref.v, -turn_rate, turn_rate)
        ref.a = clamp(ref.a, -accel, accel)
        ref.x = wrap_pi(ref.x)
        self.psi, self.r, self.a = ref.x, ref.v, ref.a


class SurgeModel:
    __slots__ = ("ref", "enabled", "u", "a")

    def __init__(self) -> None:
        self.ref = SecondOrderReference()
        self.enabled = True
        self.u = self.a = 0.0

    def configure(self, enabled: bool, omega: float, zeta: float, h: float) -> None:
        self.enabled = enabled
        self.ref.configure(omega, zeta, h)

    def reset(self, u: float, a: float = 0.0) -> None:
        self.ref.reset(u, a)
        self.u, self.a = u, a

    def step(self, command: float, forward: float, backward: float, accel: float) -> None:
        """One step towards the speed ``command`` (m/s): (3.10), then the speed and acceleration limits."""
        if not self.enabled:
            self.reset(clamp(command, -backward, forward))
            return
        ref = self.ref
        ref.step(command)
        ref.a = clamp(ref.a, -accel, accel)
        ref.v = clamp(ref.v, -backward, forward)
        self.u, self.a = ref.v, ref.a
