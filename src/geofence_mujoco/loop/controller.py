"""What drives the robot in the closed loop: a measured pose in, a saturated wheel command out.

Every controller (the paper's Möbius law, the barrier-free baseline, the Möbius law behind the
robust layer in :class:`~geofence_mujoco.loop.robust.RobustLaw`) answers the same two calls,
so the loop, the Gymnasium environment, its policies and the shield drive any of them alike:

1. :meth:`Controller.command` with the measured pose and the wheel encoders' speeds gives the
   command for the coming hold, saturated once with the robot's strategy
   (:meth:`~geofence_mujoco.core.wheels.Drive.command`);
2. :meth:`Controller.sent` tells the controller which wheel command was actually held (its
   own, or an agent's in the environment), for the controllers that remember what they sent.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

from geofence_mujoco.core.control import LawOutput
from geofence_mujoco.core.wheels import Drive, WheelCommand

Pose = tuple[float, float, float]
"""(x [m], y [m], heading [rad])."""


class Command(NamedTuple):
    """A controller's answer to one measurement."""

    wheels: WheelCommand
    """The saturated wheel command for the coming hold."""
    omega_radps: float
    """The turn rate the law asked for, before saturation [rad/s]."""
    clamped: bool
    """|E| >= delta at the measured pose (the barrier floor was in use)."""


class Controller(Protocol):
    """What the loop needs from whatever drives the robot (see the module docstring)."""

    def command(self, measured_pose: Pose, encoder_speeds: tuple[float, float] | None) -> Command:
        """The command for a measured pose, given the (left, right) wheel speeds the encoders
        report [m/s] (None where there is no reading: the robot is taken to move at its v)."""

    def sent(self, wheels: WheelCommand) -> None:
        """The wheel command actually held over the coming control period."""

    @property
    def course_tau_slip_s(self) -> float | None:
        """The slip time the controller's course estimate ended on [s]; None if it has none."""


class TurnRateLaw(Protocol):
    """A stateless turn-rate law at a constant forward speed (the Möbius law or the baseline)."""

    speed_mps: float

    def omega(self, x_m: float, y_m: float, heading_rad: float) -> LawOutput:
        """Turn rate for a measured pose."""


class LawController:
    """A stateless law as a :class:`Controller`: its turn rate at its constant speed, saturated.

    Args:
        law: the paper's Möbius law or the baseline.
        drive: the wheels the command is saturated for.
    """

    def __init__(self, law: TurnRateLaw, drive: Drive) -> None:
        self.law = law
        self.drive = drive

    def command(self, measured_pose: Pose, encoder_speeds: tuple[float, float] | None) -> Command:
        """The law's turn rate at ``measured_pose``; the encoders are not used."""
        del encoder_speeds
        out = self.law.omega(*measured_pose)
        omega = float(out.omega_radps)
        return Command(self.drive.command(self.law.speed_mps, omega), omega, bool(out.clamped))

    def sent(self, wheels: WheelCommand) -> None:
        """Nothing to remember."""

    @property
    def course_tau_slip_s(self) -> None:
        """No course estimate."""
        return None
