"""Typed stub of ``qddhand._core``, the compiled half of qddhand (pybind11 over the C++ core).

Every quantity is SI: m, rad, N, N m, A, V, s (rates in Hz). Array arguments accept anything
numpy can convert (``ArrayLike``) and are checked for shape; bad input raises ``ValueError`` or
``TypeError`` naming the argument. Functions marked "(..., 2)" accept one vector of shape (2,) or
a batch (N, 2) and return the same shape.

Whoever adds a binding extends this file: ``tests/python/test_stub.py`` names what is missing.
"""

from typing import Any, ClassVar, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

_FloatArray = NDArray[np.float64]
#: A scalar gain applied to both axes, or one value per axis (2,).
_Gains = Union[float, ArrayLike]
#: A finger: "left"/"right" or 0/1.
_SideLike = Union[str, int]

# --------------------------------------------------------------------------------------------
# Transmission, kinematics, hand frame (bind_kinematics.cpp; docs/hand.md section 3)
# --------------------------------------------------------------------------------------------

class Transmission:
    """Belt + bevel differential of one finger: theta = G q, tau_q = G^T tau_theta (docs/hand.md 3)."""

    def __init__(self, n1: float = 2.57, n2: float = 1.0) -> None:
        """n1: belt reduction (> 0); n2: bevel ratio into joint 2 (> 0). ValueError naming it."""
    @property
    def n1(self) -> float:
        """Belt reduction motor -> differential input (dimensionless)."""
    @property
    def n2(self) -> float:
        """Bevel-pair ratio into joint 2 (dimensionless)."""
    @property
    def G(self) -> _FloatArray:
        """G (2, 2): joint angles (rad) from motor angles (rad)."""
    @property
    def G_inv(self) -> _FloatArray:
        """G^-1 (2, 2): motor angles (rad) from joint angles (rad)."""
    def joint_angles(self, q: ArrayLike) -> _FloatArray:
        """Joint angles (rad) from motor angles q (rad), (..., 2)."""
    def motor_angles(self, theta: ArrayLike) -> _FloatArray:
        """Motor angles (rad) from joint angles (rad), (..., 2)."""
    def joint_velocities(self, q_dot: ArrayLike) -> _FloatArray:
        """Joint velocities (rad/s) from motor velocities (rad/s), (..., 2)."""
    def motor_velocities(self, theta_dot: ArrayLike) -> _FloatArray:
        """Motor velocities (rad/s) from joint velocities (rad/s), (..., 2)."""
    def motor_torques(self, tau_joint: ArrayLike) -> _FloatArray:
        """Motor torques (N m) giving joint torques tau_joint (N m): G^T tau, (..., 2)."""
    def joint_torques(self, tau_motor: ArrayLike) -> _FloatArray:
        """Joint torques (N m) from motor torques (N m): G^-T tau, (..., 2)."""
    def reflected_inertia(self, rotor_inertia: float) -> _FloatArray:
        """Joint-space inertia (kg m^2, (2, 2)) of two rotors of rotor_inertia (kg m^2, > 0)."""
    def __getstate__(self) -> Tuple[float, float]: ...
    def __setstate__(self, state: Tuple[float, float]) -> None: ...
    def __repr__(self) -> str: ...

class Finger2R:
    """Planar 2R finger: forward kinematics, Jacobian, analytic inverse (theta2 > 0 preferred)."""

    def __init__(
        self,
        l1: float = 0.055,
        l2: float = 0.045,
        theta_min: Optional[ArrayLike] = None,
        theta_max: Optional[ArrayLike] = None,
    ) -> None:
        """l1, l2: link lengths (m, > 0); theta_min/theta_max: joint limits (rad, (2,)),
        the thesis limits (0, -pi/2) .. (3, 3 pi/4) by default."""
    @staticmethod
    def from_config(config: HandConfigBase) -> Finger2R:
        """The finger of a hand description (finger.l1, l2 and the joint limits)."""
    @property
    def l1(self) -> float:
        """Proximal link length (m)."""
    @property
    def l2(self) -> float:
        """Distal link length (m)."""
    @property
    def theta_min(self) -> _FloatArray:
        """Lower joint limits (rad, (2,))."""
    @property
    def theta_max(self) -> _FloatArray:
        """Upper joint limits (rad, (2,))."""
    def forward(self, theta: ArrayLike) -> _FloatArray:
        """Fingertip position (m, finger frame) from joint angles (rad), (..., 2)."""
    def elbow(self, theta: ArrayLike) -> _FloatArray:
        """Joint-2 position (m) from joint angles (rad), (..., 2)."""
    def jacobian(self, theta: ArrayLike) -> _FloatArray:
        """J(theta) (m/rad, (2, 2)) with x_dot = J theta_dot."""
    def inverse(self, x: ArrayLike) -> _FloatArray:
        """Joint angles (rad, (2,)) reaching x (m) inside the limits, theta2 > 0 preferred.
        ValueError when x is unreachable or reachable only outside the joint limits."""
    def within_limits(self, theta: ArrayLike) -> bool:
        """True when theta (rad, (2,)) lies inside the joint limits (bounds included)."""
    def sample_workspace(self, n1: int = 60, n2: int = 60) -> _FloatArray:
        """Fingertip positions (m, (n1*n2, 2)) on an n1 x n2 grid over the joint limits."""
    def __getstate__(self) -> Tuple[float, float, _FloatArray, _FloatArray]: ...
    def __setstate__(self, state: Tuple[float, float, _FloatArray, _FloatArray]) -> None: ...

class HandFrame:
    """Hand frame: origin at the palm centre, X from left base to right base, Y away from the
    palm. The finger frames are mirror images; with elbows_out (the default) each finger's X
    points away from the other finger, so theta2 > 0 bends the elbows outward."""

    def __init__(self, spacing: float = 0.08, base_height: float = 0.03, elbows_out: bool = True) -> None:
        """spacing: distance between the joint-1 axes (m, > 0); base_height: their height
        above the palm (m, finite); elbows_out: finger X away from (True) or toward the other
        finger."""
    @staticmethod
    def from_config(config: HandConfigBase) -> HandFrame:
        """The frame of a hand description (hand.base_spacing, base_height, elbows_out)."""
    @property
    def spacing(self) -> float:
        """Base spacing (m)."""
    @property
    def base_height(self) -> float:
        """Joint-1 height above the palm (m)."""
    @property
    def elbows_out(self) -> bool:
        """True when each finger's X points away from the other finger."""
    def mirror(self, side: str) -> float:
        """The sign (-1 or +1) of finger X in hand X for side "left"/"right"."""
    def base(self, side: str) -> _FloatArray:
        """Joint-1 axis position (m, (2,)) of side "left"/"right" in the hand frame."""
    def to_hand(self, side: str, p_finger: ArrayLike) -> _FloatArray:
        """Points (m) from a finger frame to the hand frame, (..., 2)."""
    def to_finger(self, side: str, p_hand: ArrayLike) -> _FloatArray:
        """Points (m) from the hand frame to a finger frame, (..., 2)."""
    def vector_to_hand(self, side: str, v: ArrayLike) -> _FloatArray:
        """Directions (forces N, velocities m/s) finger -> hand, (..., 2); self-inverse."""
    def __getstate__(self) -> Tuple[float, float, bool]: ...
    def __setstate__(self, state: Tuple[float, float, bool]) -> None: ...

def joint_impedance_torque(
    theta_d: ArrayLike,
    stiffness: ArrayLike,
    damping: ArrayLike,
    theta: ArrayLike,
    theta_dot: ArrayLike,
) -> _FloatArray:
    """tau = K (theta_d - theta) - B theta_dot (N m, (2,)); theta_d, theta in rad, theta_dot in
    rad/s, K in N m/rad, B in N m s/rad (diagonals, finite, >= 0)."""

def cartesian_impedance_torque(
    finger: Finger2R,
    x_d: ArrayLike,
    stiffness: ArrayLike,
    damping: ArrayLike,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    force_limit: Optional[_Gains] = None,
    special_case: bool = True,
    theta2_threshold: float = 0.05,
    tau_star: float = 0.03,
) -> Dict[str, Any]:
    """Cartesian impedance: F = Kx (x_d - x) - Bx x_dot (x_d in m, Kx in N/m, Bx in N s/m)
    clamped per axis to force_limit (N; one value for both axes, (2,), or None), tau = J^T F,
    and tau_2 = tau_star (N m) while theta2 < theta2_threshold (rad). Returns a dict with
    tau_joint (N m, (2,)), force (N, (2,)), special_case_active, force_limited."""

# --------------------------------------------------------------------------------------------
# FOC maths (bind_foc.cpp; docs/hand.md section 4)
# --------------------------------------------------------------------------------------------

def clarke(abc: ArrayLike) -> _FloatArray:
    """Amplitude-invariant Clarke: (..., 3) phase values (a, b, c) (A or V) -> (..., 2)
    (alpha, beta)."""

def inverse_clarke(alpha_beta: ArrayLike) -> _FloatArray:
    """Inverse Clarke (zero-sequence free): (..., 2) -> (..., 3)."""

def park(alpha_beta: ArrayLike, theta_e: ArrayLike) -> _FloatArray:
    """Park: (..., 2) (alpha, beta) and electrical angle(s) (rad; one, or one per row) ->
    (..., 2) (d, q)."""

def inverse_park(dq: ArrayLike, theta_e: ArrayLike) -> _FloatArray:
    """Inverse Park: (..., 2) (d, q) and electrical angle(s) (rad) -> (..., 2) (alpha, beta)."""

def svpwm(v_alpha_beta: ArrayLike, v_bus: float) -> _FloatArray:
    """Space-vector modulation: (..., 2) voltage vectors (V) on a v_bus (V, > 0) bus -> (..., 3)
    duties in [0, 1]. Vectors beyond v_bus/sqrt(3) are scaled onto that circle."""

def phase_voltages(duties: ArrayLike, v_bus: float) -> _FloatArray:
    """Zero-sequence-free phase voltages (V, (..., 3)) that duties (..., 3) apply on v_bus (V)."""

def svpwm_linear_limit(v_bus: float) -> float:
    """Largest voltage vector (V) SVPWM makes without clipping: v_bus / sqrt(3)."""

class PiController:
    """PI controller with output limit and conditional-integration anti-windup."""

    def __init__(self, kp: float, ki: float, limit: float) -> None:
        """kp (>= 0, output per unit error), ki (>= 0, output per unit error per s),
        limit (> 0): |output| <= limit, and the integrator is held within it."""
    def step(self, error: float, dt: float) -> float:
        """One step with error (finite) over dt (s, > 0); returns the limited output."""
    def reset(self) -> None:
        """Zeroes the integrator."""
    @property
    def integral(self) -> float:
        """The integral term (output units)."""
    @property
    def kp(self) -> float:
        """Proportional gain."""
    @property
    def ki(self) -> float:
        """Integral gain (per s)."""
    @property
    def limit(self) -> float:
        """Output limit."""
    def __getstate__(self) -> Tuple[float, float, float, float]: ...
    def __setstate__(self, state: Tuple[float, float, float, float]) -> None: ...

# --------------------------------------------------------------------------------------------
# Hand description (bind_config.cpp); qddhand.HandConfig subclasses HandConfigBase
# --------------------------------------------------------------------------------------------

class HandConfigSection:
    """One section of a HandConfig (e.g. cfg.motor): attribute reads and writes reach the
    config; writes are checked against the field's rule (ValueError naming the field)."""

    def __getattr__(self, name: str) -> float: ...
    def __setattr__(self, name: str, value: float) -> None: ...
    def __dir__(self) -> List[str]: ...
    def __repr__(self) -> str: ...

class HandConfigBase:
    """The hand description (SI units). Sections: finger, hand, transmission, motor, driver,
    encoder, control, contact; e.g. cfg.motor.kv. Defaults are the thesis values and the
    documented assumptions of docs/hand.md section 5."""

    def __init__(self) -> None: ...
    def get(self, name: str) -> float:
        """Value of a dotted field, e.g. get("motor.kv") (in the field's SI unit)."""
    def set(self, name: str, value: float) -> None:
        """Sets a dotted field after checking its rule; KeyError for an unknown field,
        TypeError for a non-number, ValueError naming the field for a bad value."""
    def validate(self) -> None:
        """Checks every field and the relations between them; ValueError naming the field."""
    def copy(self) -> "HandConfigBase":
        """An independent copy."""
    @property
    def torque_constant(self) -> float:
        """kt = 60 / (2 pi KV) (N m/A)."""
    @staticmethod
    def fields() -> List[Tuple[str, str, str]]:
        """(dotted name, SI unit, rule) for every field, in protocol register order."""
    @staticmethod
    def sections() -> List[str]:
        """Section names in order."""
    @property
    def finger(self) -> HandConfigSection:
        """Links (m), joint limits (rad), link masses (kg), joint friction (N m s/rad)."""
    @property
    def hand(self) -> HandConfigSection:
        """Base spacing and height (m)."""
    @property
    def transmission(self) -> HandConfigSection:
        """Belt reduction n1 and bevel ratio n2."""
    @property
    def motor(self) -> HandConfigSection:
        """KV (rpm/V), pole pairs, R (ohm), L (H), inertia (kg m^2), friction, cogging,
        current limit (A), thermal model (K/W, J/K, degC)."""
    @property
    def driver(self) -> HandConfigSection:
        """Bus (V), PWM (Hz), current sensing (V/A, A), ADC."""
    @property
    def encoder(self) -> HandConfigSection:
        """Counts per revolution."""
    @property
    def control(self) -> HandConfigSection:
        """Loop rates (Hz), current PI gains, switches, tau* (rad, N m), watchdog (s)."""
    @property
    def contact(self) -> HandConfigSection:
        """Fixed-surface stiffness (N/m), damping (N s/m), friction coefficient."""
    def __eq__(self, other: object) -> bool: ...
    def __getstate__(self) -> Dict[str, float]: ...
    def __setstate__(self, state: Dict[str, float]) -> None: ...

# --------------------------------------------------------------------------------------------
# The per-finger control stack (bind_controller.cpp)
# --------------------------------------------------------------------------------------------

class ControlMode:
    """What the impedance loop does."""

    IDLE: ClassVar["ControlMode"]
    JOINT: ClassVar["ControlMode"]
    CARTESIAN: ClassVar["ControlMode"]
    CURRENT: ClassVar["ControlMode"]
    __members__: ClassVar[Dict[str, "ControlMode"]]
    def __init__(self, value: int) -> None: ...
    def __int__(self) -> int: ...
    def __index__(self) -> int: ...
    def __eq__(self, other: object) -> bool: ...
    def __hash__(self) -> int: ...
    def __getstate__(self) -> int: ...
    def __setstate__(self, state: int) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def value(self) -> int: ...

#: Fault bit: a winding temperature estimate passed motor.max_temperature (latched).
FAULT_OVER_TEMPERATURE: int
#: Fault bit: a NaN/inf current reading (latched).
FAULT_SENSOR: int

class FingerController:
    """The control stack of one finger as the firmware runs it: call tick() at the FOC rate
    with raw encoder counts and phase currents; apply the duties it returns."""

    def __init__(self, config: HandConfigBase) -> None:
        """ValueError naming the offending config field."""
    def set_encoder_reference(self, raw: Sequence[int], q: ArrayLike) -> None:
        """Declares that raw encoder counts (2,) correspond to motor angles q (rad, (2,))."""
    def joint_impedance(self, theta_d: ArrayLike, stiffness: _Gains, damping: _Gains) -> None:
        """Joint impedance: theta_d (rad), stiffness (N m/rad), damping (N m s/rad)."""
    def cartesian_impedance(
        self, x_d: ArrayLike, stiffness: _Gains, damping: _Gains, force_limit: Optional[_Gains] = None
    ) -> None:
        """Cartesian impedance: x_d (m, finger frame), stiffness (N/m), damping (N s/m),
        force_limit (N per axis, None for none)."""
    def idle(self) -> None:
        """Zero current references (limp)."""
    def clear_faults(self) -> None:
        """Clears latched faults (a persisting cause latches them again)."""
    def tick(self, encoder_raw: Sequence[int], currents: ArrayLike) -> _FloatArray:
        """One FOC tick: raw counts (2,) and phase currents (A, (2, 3)); returns duties (2, 3)
        in [0, 1]."""
    @property
    def state(self) -> Dict[str, Any]:
        """Latest state (SI units): q, q_dot, theta, theta_dot, x, x_dot, force,
        tau_joint_desired, tau_joint, tau_motor, iq_ref, i_q, i_d, u_q, u_d, temperature
        (degC), faults, ticks, mode, special_case_active, force_limited, current_limited,
        trigger_armed, trigger_fired."""
    @property
    def torque_constant(self) -> float:
        """kt (N m/A)."""
    @property
    def foc_period(self) -> float:
        """FOC tick (s)."""
    @property
    def impedance_period(self) -> float:
        """Impedance tick (s)."""

# --------------------------------------------------------------------------------------------
# Simulated plant (bind_plant.cpp)
# --------------------------------------------------------------------------------------------

class FingerPort:
    """One finger's command port, the same on every backend (HandSim.finger_port(side),
    FingerDrive.finger_port, SerialFinger.finger_port): each command goes to the firmware
    application and raises CommandRefusedError when it refuses (over serial
    DeviceRefusedError naming the finger, and the LinkError subtypes when the link fails)."""

    def set_idle(self) -> None:
        """Zero current (also ends the safe state)."""
    def set_joint_impedance(self, theta_d: ArrayLike, stiffness: _Gains, damping: _Gains) -> None:
        """Joint impedance: theta_d (rad), stiffness (N m/rad), damping (N m s/rad)."""
    def set_cartesian_impedance(
        self, x_d: ArrayLike, stiffness: _Gains, damping: _Gains, force_limit: Optional[_Gains] = None
    ) -> None:
        """Cartesian impedance (finger frame): x_d (m), stiffness (N/m), damping (N s/m),
        force_limit (N; None or inf for none)."""
    def set_motor_currents(self, i_q: ArrayLike) -> None:
        """Motor current mode: i_q references (A) of both motors, each within motor.max_current."""
    def arm_trigger(
        self,
        displacement: float,
        x_d: ArrayLike,
        stiffness: _Gains,
        damping: _Gains,
        force_limit: Optional[_Gains] = None,
    ) -> None:
        """Smack-and-snatch: past displacement (m), switch to this Cartesian command."""
    def disarm_trigger(self) -> None:
        """Disarms a waiting trigger."""
    def clear_faults(self) -> None:
        """Clears latched controller and firmware faults (the mode stays)."""
    def follow(
        self, path: ArrayLike, stiffness: _Gains, damping: _Gains,
        force_limit: Optional[_Gains] = None, loop: bool = False
    ) -> None:
        """Plays an (N, 7) path (qddhand.paths) on the firmware's ring from the tip, the host
        topping it up (a looping path must fit the ring)."""
    def stop_trajectory(self) -> None:
        """Stops and empties the ring (the finger holds its last target)."""
    def get_param(self, name: Union[str, int]) -> float:
        """Reads a register by dotted name or id (index into HandConfig.field_names())."""
    def set_param(self, name: Union[str, int], value: float) -> float:
        """Writes a register (idle only); returns the value the finger holds."""
    def start_calibration(self, steps: int = 15) -> None:
        """Starts a calibration run (bits of qddhand.calibration.STEPS)."""
    @property
    def faults(self) -> int:
        """Latched fault bits as last known."""
    @property
    def remote(self) -> bool:
        """True over a serial link."""
    @property
    def who(self) -> str:
        """'left finger (port)' over a link; '' in process."""

class FingerDrive:
    """The finger firmware application (FingerApp, float: the code the ESP32 runs) with its
    motors, drivers and sensors, on a mechanism a world simulator integrates: advance(theta,
    theta_dot, dt) runs the FOC ticks within dt and returns the mean joint torques (N m) the
    motors deliver (rotor inertia not included: add Transmission.reflected_inertia as armature).
    Commands go to the app and raise CommandRefusedError when it refuses them."""

    def __init__(
        self, config: HandConfigBase, side: str = "left", seed: int = 0, world_friction: bool = False,
        truth: Optional[HandTruth] = None,
    ) -> None:
        """world_friction: the world applies the motors' Coulomb friction (the MuJoCo world: dry
        friction on one tendon per motor); else the drive applies it, regularised. truth: the
        hidden truth (docs/calibration.md): this side's motor truths and the plant's motor,
        driver and encoder sections build the motors; a plant differing from config elsewhere
        raises ValueError naming the field."""
    @property
    def world_friction(self) -> bool: ...
    @property
    def has_truth(self) -> bool:
        """True when the motors deviate from the description (a hidden truth)."""
    @property
    def true_motors(self) -> Tuple[Dict[str, float], Dict[str, float]]:
        """Both true motors' rotor_inertia (kg m^2), coulomb_friction (N m), viscous_friction
        (N m s/rad), truth included: what the world carries as armature and dry friction."""
    def calibration(self) -> Dict[str, Any]:
        """The finger's last calibration report (applied_steps: the record in use)."""
    def reboot(self, theta: ArrayLike) -> None:
        """Power-cycles the app at the world's joint angles theta (rad): the stored record is
        loaded, the pose taken for the homing pose (refined by a stored joint zero)."""
    def calibration_store(self) -> bytes:
        """The bytes the finger's store holds (empty: none)."""
    def set_calibration_store(self, data: bytes) -> None:
        """Replaces the store's bytes (read at reboot)."""
    @property
    def feeder_pending(self) -> int:
        """Segments queued on the host side, not yet in the ring."""
    heartbeat: bool
    """True (default): each impedance tick feeds the app's watchdog, as a host would."""
    def place(self, theta: ArrayLike) -> None:
        """Re-homes the encoders at theta (rad), currents to zero (after a world teleport)."""
    def advance(self, theta: ArrayLike, theta_dot: ArrayLike, dt: float) -> _FloatArray:
        """Runs the FOC ticks within the next dt (s) at joint state theta (rad), theta_dot
        (rad/s); returns the mean joint torques (N m, (2,))."""
    def couple(
        self, qpos: _FloatArray, qvel: _FloatArray, qfrc_applied: _FloatArray, qadr: int, dadr: int
    ) -> None:
        """Binds MjData.qpos/qvel/qfrc_applied and this finger's joint addresses (step_pair)."""
    @staticmethod
    def step_pair(left: "FingerDrive", right: "FingerDrive", dt: float) -> int:
        """Both coupled drives advance dt (s) and write their joint torques (N m) into
        qfrc_applied; returns the impedance ticks run (0 or 1)."""
    def set_contact_force(self, fx: float, fy: float) -> None:
        """Net contact force (N, finger frame) on the finger's links, recorded as truth."""
    def state(self, t: float) -> Any:
        """The FingerState (backend 'mujoco', with truth) after the latest impedance tick;
        t is the hand time (s)."""
    def start_recording(self, capacity: int = 4096) -> None:
        """Starts recording (one row per impedance tick; capacity rows reserved)."""
    def stop_recording(self) -> None: ...
    @property
    def rows(self) -> int:
        """Rows recorded."""
    @staticmethod
    def recording(left: "FingerDrive", right: "FingerDrive") -> Dict[str, _FloatArray]:
        """{'t' (s), '<side>.<column>'}: the schema's mujoco columns (docs/state.md)."""
    @staticmethod
    def take_recording(left: "FingerDrive", right: "FingerDrive") -> Dict[str, _FloatArray]:
        """The rows since the last take (or start), as recording(); recording goes on."""
    @property
    def faults(self) -> int:
        """Latched fault bits."""
    @property
    def time(self) -> float:
        """Drive time (s)."""
    @property
    def period(self) -> float:
        """Impedance period now (s): follows control.impedance_rate."""
    @property
    def foc_period(self) -> float:
        """FOC period now (s)."""
    @property
    def impedance_period(self) -> float:
        """Impedance period now (s)."""
    @property
    def finger_port(self) -> FingerPort:
        """The finger's command port: the app's command API, paths through the drive's feeder."""

class WorldStepper:
    """The MuJoCo world's per-physics-step work in C++: both FingerDrives, mj_step (through the
    loaded library's address), the hand pose, the contact scan (backends/mujoco.py): the
    world's only step. Refuses a library of another version (ValueError naming both)."""

    def __init__(
        self, left: FingerDrive, right: FingerDrive, model: int, data: int, mj_step: int,
        mj_version: int, owner: Sequence[int], objects: int, hand_qadr: Sequence[int],
        pose0: Sequence[float], mirror: Sequence[float], dt: float
    ) -> None: ...
    def run(self, steps: int, contacts: bool) -> int:
        """Runs physics steps of dt (s); returns the impedance ticks of the last one."""
    @property
    def pose(self) -> _FloatArray:
        """Hand pose (x, z, phi) (m, m, rad), a live view."""
    @property
    def force(self) -> _FloatArray:
        """(objects, 5) normal forces (N) on each object from left, right, palm, table, others."""
    @property
    def peak_force(self) -> _FloatArray:
        """Peak normal force (N) on each object; live, writable."""
    @property
    def peak_finger_force(self) -> _FloatArray:
        """Peak normal force (N) of a finger on each object; live, writable."""
    @property
    def tip_force(self) -> _FloatArray:
        """(2, 2) net contact force (N) on each finger, hand frame."""

WORLD_STEPPER_MUJOCO_VERSION: int  #: mjVERSION_HEADER of the headers WorldStepper was built with
WORLD_STEPPER_MUJOCO_RELEASE: str  #: that mujoco package's __version__ (the wheel requires it)

def link_inertials(config: HandConfigBase) -> Tuple[Dict[str, float], Dict[str, float]]:
    """Both links' mass properties as the internal plant models them (uniform rods, the tip
    lumped into link 2): {'mass' kg, 'com' m from the link's joint, 'inertia' kg m^2 about the
    COM normal to the plane}; the MJCF's <inertial> elements come from here."""

def link_mass_matrix(config: HandConfigBase, theta: ArrayLike) -> _FloatArray:
    """The internal plant's link inertia matrix M(theta) (kg m^2, (2, 2)), without rotors."""

def link_gravity_torque(
    config: HandConfigBase, theta: ArrayLike, gravity: ArrayLike = ...
) -> _FloatArray:
    """The plant's gravity torques g(theta) (N m) for gravity (m/s^2, finger frame)."""

class FingerPlant:
    """One simulated finger as hardware: sense() gives what the MCU reads, apply() takes PWM
    duties, advance(dt) moves time on; drive it with a FingerController tick by tick."""

    def __init__(
        self,
        config: HandConfigBase,
        side: str = "left",
        seed: int = 0,
        substeps: int = 1,
        finger_attached: bool = True,
        gravity: bool = True,
        gravity_vector: ArrayLike = (0.0, -9.81),
        hold: str = "free",
        sensor_noise: bool = True,
        mechanical_ratio: int = 1,
    ) -> None: ...
    def set_joint_angles(self, theta: ArrayLike) -> None:
        """Puts the finger at rest at theta (rad)."""
    def sense(self) -> Tuple[List[int], _FloatArray]:
        """(raw encoder counts (2,), measured phase currents (2, 3) in A)."""
    @property
    def encoder_raw(self) -> List[int]:
        """Raw encoder counts (2,) alone (no current reading, no noise drawn): for homing."""
    def apply(self, duties: ArrayLike) -> None:
        """PWM duties (2, 3) in [0, 1], held until the next apply."""
    def advance(self, dt: float) -> None:
        """Integrates dt (s) in fixed sub-steps; RuntimeError naming the cause on divergence."""
    def set_external_force(self, force: ArrayLike) -> None:
        """Fingertip force (N, finger frame), held."""
    def set_surface(self, point: ArrayLike, normal: ArrayLike) -> None:
        """A fixed surface through point (m) with outward normal, finger frame."""
    def clear_surface(self) -> None:
        """Removes the surface."""
    @property
    def theta(self) -> _FloatArray:
        """True joint angles (rad)."""
    @property
    def theta_dot(self) -> _FloatArray:
        """True joint velocities (rad/s)."""
    @property
    def q(self) -> _FloatArray:
        """True motor angles (rad)."""
    @property
    def x(self) -> _FloatArray:
        """True fingertip position (m)."""
    @property
    def contact_force(self) -> _FloatArray:
        """Surface force on the tip (N)."""
    @property
    def shaft_torque(self) -> _FloatArray:
        """Torques the rotors deliver (N m)."""
    @property
    def winding_temperature(self) -> _FloatArray:
        """True winding temperatures (deg C)."""
    @property
    def time(self) -> float:
        """Plant time (s)."""
    @property
    def foc_period(self) -> float:
        """FOC period (s)."""

class HandTruth:
    """The hidden truth of a simulated hand: the plant's description and per-motor deviations
    (electrical offset in rad, encoder direction, scales, sense offsets in A, faults)."""

    def __init__(self, plant: HandConfigBase) -> None: ...
    @staticmethod
    def fields() -> List[Tuple[str, str, str]]:
        """[(name, unit, rule)] of every per-motor field."""
    plant: HandConfigBase
    def get(self, side: int, motor: int, name: str) -> float:
        """One motor's field (its unit: fields())."""
    def set(self, side: int, motor: int, name: str, value: float) -> None:
        """Sets one motor's field; ValueError when its rule is broken."""
    def nominal(self, side: int, motor: int) -> bool:
        """True when that motor is as described."""

def calibration_text(error: int, motor: int, value: float, reference: float) -> str:
    """The sentence for a calibration error code (docs/calibration.md)."""

class HandSim:
    """The simulated two-finger hand: the finger firmware application (FingerApp, float) of
    each finger on its plant (motors, driver, sensors, finger dynamics), run and recorded in
    C++. Commands go to the app and raise CommandRefusedError when it refuses; sides are 0
    (left) and 1 (right); SI units."""

    def __init__(
        self,
        config: HandConfigBase,
        seed: int = 0,
        substeps: int = 1,
        finger_attached: bool = True,
        gravity: bool = True,
        gravity_vector: ArrayLike = (0.0, -9.81),
        hold: str = "free",
        sensor_noise: bool = True,
        mechanical_ratio: int = 1,
        truth: Optional[HandTruth] = None,
    ) -> None:
        """gravity_vector in m/s^2 (finger frame); substeps: electrical steps per FOC tick;
        mechanical_ratio: electrical steps per mechanical step (at most substeps); truth: the
        plants' hidden truth (docs/calibration.md), None: as config describes."""
    def calibration(self, side: int) -> Dict[str, Any]:
        """The finger's calibration report (angles in rad, currents in A) and applied_steps."""
    def reboot(self, side: int) -> None:
        """Power-cycles a finger's app: its stored calibration is loaded."""
    def calibration_store(self, side: int) -> bytes:
        """The bytes the finger's calibration store holds (empty: none)."""
    def set_calibration_store(self, side: int, data: bytes) -> None:
        """Replaces the store's bytes (read at the next reboot)."""
    def true_motor_angles(self, side: int) -> _FloatArray:
        """True motor angles (rad) of a finger's plant."""
    def path_pending(self, side: int) -> int:
        """Segments of the path not yet handed to the ring."""
    def set_heartbeat(self, on: bool) -> None:
        """Feeds (True) or starves both watchdogs each impedance period."""
    @property
    def heartbeat(self) -> bool:
        """Heartbeat on."""
    def place(self, side: int, theta: ArrayLike) -> None:
        """Puts a finger at rest at theta (rad) and re-homes its encoders there."""
    def run(self, periods: int) -> None:
        """Runs impedance periods in C++; RuntimeError naming the likely cause on divergence."""
    def state(self, side: int) -> Any:
        """The finger's FingerState: the app's report and the plant's truth."""
    def start_recording(self, capacity: int) -> None:
        """Reserves capacity rows and starts recording."""
    def stop_recording(self) -> Dict[str, _FloatArray]:
        """Stops recording; {'t', '<side>.<column>'}, one row per impedance period."""
    def take_recording(self) -> Dict[str, _FloatArray]:
        """The rows since the last take (or start); recording goes on (streaming)."""
    def faults(self, side: int) -> int:
        """Latched fault bits (FaultBits | FirmwareFaultBits)."""
    def set_external_force(self, side: int, force: ArrayLike) -> None:
        """Fingertip force (N, finger frame), held."""
    def set_external_motor_torque(self, side: int, torque: ArrayLike) -> None:
        """Torques on the rotors (N m), held."""
    def set_surface(self, side: int, point: ArrayLike, normal: ArrayLike) -> None:
        """A fixed surface through point (m) with outward normal, finger frame."""
    def clear_surface(self, side: int) -> None:
        """Removes the surface."""
    @property
    def recording(self) -> bool:
        """True while recording."""
    @property
    def rows(self) -> int:
        """Rows recorded so far."""
    @property
    def time(self) -> float:
        """Hand time (s)."""
    @property
    def period(self) -> float:
        """Impedance period now (s), from the left app (follows impedance_rate)."""
    @property
    def foc_period(self) -> float:
        """FOC period now (s)."""
    @property
    def substep(self) -> float:
        """Plant integration sub-step (s)."""
    @property
    def torque_constant(self) -> float:
        """kt (N m/A)."""
    def finger_port(self, side: int) -> FingerPort:
        """The finger's command port: the app's command API, paths fed from C++."""

# --------------------------------------------------------------------------------------------
# The state and recording schema (bind_record.cpp; docs/state.md)
# --------------------------------------------------------------------------------------------

#: The column table: one dict per column (name, width, unit, frame, source, backends, meaning).
SCHEMA: Tuple[Dict[str, Any], ...]
#: Fault bits by name: {"bit": mask, "what": sentence} (qdd/report.hpp kFaultNames).
FAULTS: Dict[str, Dict[str, Any]]
#: Rad beyond a joint limit that trips the joint_limit fault.
JOINT_LIMIT_MARGIN: float

def fault_names(faults: int) -> List[str]:
    """Names of the fault bits set in a faults byte, e.g. ['watchdog']."""

class CommandRefusedError(ValueError):
    """The firmware application refused a command; the message names it and the remedy."""

class FingerState:
    """One finger's state after the latest impedance tick, the same on every backend (SI
    units, finger frame; docs/state.md). A column the backend does not produce raises
    AttributeError."""

    @property
    def t(self) -> float:
        """Hand time (s); device time over serial."""
    @property
    def backend(self) -> str:
        """'internal', 'mujoco' or 'serial'."""
    @property
    def age(self) -> float:
        """Seconds since this report arrived (s): the telemetry frame's age when the state was
        read over serial; 0 on simulators, whose report is the current tick's."""
    @property
    def fault_names(self) -> List[str]:
        """Names of the latched faults; [] when none."""
    def to_dict(self) -> Dict[str, Any]:
        """Every column this backend produces, and 't'."""
    # FingerState columns: generated by `python -m qddhand.protocol_doc --write`; do not edit
    @property
    def seq(self) -> float:
        """the report's sequence number: impedance ticks since the app was configured (simulators; a parameter write restarts it), telemetry frames over serial; +1 per row, so a gap is a lost sample; backends: internal, mujoco, serial."""
    @property
    def mode(self) -> float:
        """control mode: 0 idle, 1 joint, 2 Cartesian, 3 motor currents; backends: internal, mujoco, serial."""
    @property
    def faults(self) -> float:
        """latched fault bits (names: qddhand.fault_names); 0 when none; backends: internal, mujoco, serial."""
    @property
    def special_case_active(self) -> float:
        """1 while the tau* rule replaces the joint-2 torque; backends: internal, mujoco, serial."""
    @property
    def force_limited(self) -> float:
        """1 when the Cartesian force limit clamped this tick; backends: internal, mujoco, serial."""
    @property
    def current_limited(self) -> float:
        """1 when a motor current reference hit its limit (motor.max_current, thermally derated); backends: internal, mujoco, serial."""
    @property
    def trigger_armed(self) -> float:
        """1 while a stiffness trigger waits; backends: internal, mujoco, serial."""
    @property
    def trigger_fired(self) -> float:
        """1 once the armed trigger has fired; backends: internal, mujoco, serial."""
    @property
    def trajectory_running(self) -> float:
        """1 while the firmware's trajectory ring plays; backends: internal, mujoco, serial."""
    @property
    def safe_state(self) -> float:
        """1 in the damping-only safe state after a watchdog or joint-limit trip; backends: internal, mujoco, serial."""
    @property
    def q(self) -> _FloatArray:
        """motor angles from the encoders (multi-turn) (rad); backends: internal, mujoco, serial (serial with q)."""
    @property
    def q_dot(self) -> _FloatArray:
        """motor velocities, filtered encoder differences over one impedance period (rad/s); backends: internal, mujoco, serial (serial with q_dot)."""
    @property
    def theta(self) -> _FloatArray:
        """joint angles, G q (rad); backends: internal, mujoco, serial (serial with q)."""
    @property
    def theta_dot(self) -> _FloatArray:
        """joint velocities, G q_dot (rad/s); backends: internal, mujoco, serial (serial with q_dot)."""
    @property
    def x(self) -> _FloatArray:
        """fingertip position, fk(theta) (m); backends: internal, mujoco, serial (serial with q)."""
    @property
    def x_dot(self) -> _FloatArray:
        """fingertip velocity, J(theta) theta_dot (m/s); backends: internal, mujoco, serial (serial with q, q_dot)."""
    @property
    def i_q(self) -> _FloatArray:
        """measured quadrature currents (A); backends: internal, mujoco, serial (serial with i_q)."""
    @property
    def i_d(self) -> _FloatArray:
        """measured direct currents (A); backends: internal, mujoco, serial (serial with i_d)."""
    @property
    def tau_joint(self) -> _FloatArray:
        """joint torques the motor references stand for, after the current limit (N m); backends: internal, mujoco, serial (serial with tau_joint)."""
    @property
    def tau_motor(self) -> _FloatArray:
        """motor torque references after the current limit (N m); backends: internal, mujoco, serial (serial with tau_motor)."""
    @property
    def temperature(self) -> _FloatArray:
        """winding temperature estimates of the thermal model (degC); backends: internal, mujoco, serial (serial with temperature)."""
    @property
    def thermal_budget(self) -> _FloatArray:
        """seconds each motor may still carry motor.max_current before its current limit derates (docs/hand.md section 4); inf when that current is sustainable (s); backends: internal, mujoco, serial (serial with temperature)."""
    @property
    def force(self) -> _FloatArray:
        """fingertip force the applied joint torques stand for, J^-T tau_joint (proprioception); NaN at a singular pose (N); backends: internal, mujoco, serial (serial with q, tau_joint)."""
    @property
    def force_command(self) -> _FloatArray:
        """the Cartesian law's force after the force limit; 0 in joint and idle mode (N); backends: internal, mujoco, serial (serial with force_command)."""
    @property
    def x_desired(self) -> _FloatArray:
        """Cartesian setpoint in effect (trajectory samples included); NaN unless Cartesian (m); backends: internal, mujoco, serial (serial with desired)."""
    @property
    def theta_desired(self) -> _FloatArray:
        """joint setpoint in effect; NaN unless joint mode (rad); backends: internal, mujoco, serial (serial with desired)."""
    @property
    def iq_ref(self) -> _FloatArray:
        """i_q references (A); backends: internal, mujoco, serial (serial with iq_ref)."""
    @property
    def u_q(self) -> _FloatArray:
        """commanded U_q (V); backends: internal, mujoco, serial (serial with u_q)."""
    @property
    def u_d(self) -> _FloatArray:
        """commanded U_d (V); backends: internal, mujoco, serial (serial with u_d)."""
    @property
    def tau_joint_desired(self) -> _FloatArray:
        """the impedance law's joint torques before limits (N m); backends: internal, mujoco, serial (serial with tau_joint_desired)."""
    @property
    def theta_true(self) -> _FloatArray:
        """true joint angles (rad); backends: internal, mujoco."""
    @property
    def theta_dot_true(self) -> _FloatArray:
        """true joint velocities (rad/s); backends: internal, mujoco."""
    @property
    def x_true(self) -> _FloatArray:
        """true fingertip position (m); backends: internal, mujoco."""
    @property
    def contact_force(self) -> _FloatArray:
        """contact force on the finger: the surface (internal) or every contact of the finger's links (MuJoCo), on the finger (N); backends: internal, mujoco."""
    @property
    def i_q_true(self) -> _FloatArray:
        """true quadrature currents (A); backends: internal, mujoco."""
    @property
    def i_d_true(self) -> _FloatArray:
        """true direct currents (A); backends: internal, mujoco."""
    @property
    def temperature_true(self) -> _FloatArray:
        """true winding temperatures (degC); backends: internal, mujoco."""
    @property
    def shaft_torque(self) -> _FloatArray:
        """torque each motor delivers to the transmission (the internal plant's dynamometer) (N m); backends: internal."""
    # end of FingerState columns

# --------------------------------------------------------------------------------------------
# Link protocol, serial client and virtual hand (bind_serial.cpp, bind_virtual.cpp)
# --------------------------------------------------------------------------------------------

#: Protocol version spoken by this build (checked in the handshake).
PROTOCOL_VERSION: int

def config_hash(config: HandConfigBase) -> int:
    """The protocol's fingerprint of a hand description (HelloReply's config_hash, u32)."""

def telemetry_rate_for(impedance_rate: float, baud: float = 921600.0,
                       columns: Optional[Sequence[str]] = None) -> float:
    """The telemetry rate (Hz) 'every tick' asks for with these columns (None: the default
    set): every impedance tick when the line carries it, else every n-th tick for the smallest
    n that fits in 80 % of it."""

def telemetry_capacity(baud: float = 921600.0, columns: Optional[Sequence[str]] = None) -> float:
    """Telemetry frames per second (Hz) 80 % of a line of this baud carries with these columns."""

def telemetry_payload_size(columns: Optional[Sequence[str]] = None) -> int:
    """Payload bytes of a telemetry frame with these columns (None: the default set)."""

def wire_bytes(payload: int) -> int:
    """Bytes one frame of this payload takes on the wire at most (COBS, CRC, delimiters)."""

def serial_columns(telemetry: Optional[Sequence[str]] = None) -> List[str]:
    """The state and recording columns a serial link produces with these telemetry columns."""

#: The interface table's messages (cpp/include/qdd/interface.hpp): name, id, payload, size,
#: answer, rules, meaning, fields (name, type, count, bytes, unit, bound, meaning, fields).
MESSAGES: Tuple[Dict[str, Any], ...]
#: The telemetry columns: name, bit, wire, scale, bytes, unit, frame, default, meaning.
TELEMETRY_COLUMNS: Tuple[Dict[str, Any], ...]
#: Bytes of a telemetry frame's fixed header.
TELEMETRY_HEADER_SIZE: int
#: The telemetry columns a connect asks for unless told otherwise.
DEFAULT_TELEMETRY: List[str]
#: Bytes on the wire per message type, e.g. {"telemetry": 69, ...}.
PROTOCOL_WIRE_SIZES: Dict[str, int]

def protocol_encode(type: int, seq: int, payload: bytes) -> bytes:
    """One frame on the wire (COBS + CRC-16 + 0x00 delimiter), for tests and tools."""

def protocol_decode(wire: bytes) -> Tuple[int, int, bytes]:
    """(type, seq, payload) of one frame; ValueError on a bad frame or CRC."""

class LinkError(ConnectionError):
    """A serial-link failure."""

class LinkTimeoutError(LinkError, TimeoutError):
    """No answer within the allowed time."""

class FingerLostError(LinkError):
    """A finger vanished (hang-up) or went silent: no telemetry for its watchdog period."""

class DisconnectedError(FingerLostError):
    """The device went away (port closed or vanished)."""

class DeviceRefusedError(LinkError, CommandRefusedError):
    """The device refused a command (validation, mode or latched fault); the message names
    the command, the register for parameters, and the remedy."""

class VersionMismatchError(LinkError):
    """The device speaks another protocol version."""

class SerialFinger:
    """One finger over its serial port (real or virtual): handshake, commands acknowledged by
    the MCU, telemetry decoded into the finger's report in a reader thread, heartbeat for the
    MCU watchdog, the trajectory feeder (docs/protocol.md). A refusal raises
    DeviceRefusedError naming the command (and the register) and the remedy."""

    def __init__(
        self,
        port: str,
        baud: float = 921600.0,
        timeout: float = 0.5,
        heartbeat: float = 0.02,
        telemetry_rate: Optional[float] = None,
        session_id: int = 0,
        retries: int = 10,
        config: Optional[HandConfigBase] = None,
        telemetry: Optional[Sequence[str]] = None,
    ) -> None:
        """baud (bit/s, a termios rate), timeout (s, bound on one request, at most 60),
        heartbeat period (s; 0 off, else 0.001 to control.watchdog_timeout / 2),
        telemetry_rate (Hz; None: every impedance tick the line carries, following
        control.impedance_rate; a rate the line cannot carry is refused); telemetry: the
        column names (TELEMETRY_COLUMNS; None: DEFAULT_TELEMETRY);
        retries: re-sends, with the same seq, of a command whose answer has not come (0..50);
        config: the hand description telemetry is rebuilt with (default: the thesis hand)."""
    def close(self) -> None:
        """Sends idle (best effort) and closes the port."""
    @property
    def connected(self) -> bool:
        """True while the link is up."""
    @property
    def port(self) -> str:
        """The port path."""
    @property
    def device(self) -> Dict[str, Any]:
        """What the device reported in the handshake."""
    @property
    def config(self) -> HandConfigBase:
        """The description in use here (follows every applied set_param)."""
    def set_config(self, config: HandConfigBase) -> None:
        """The hand description telemetry is rebuilt with."""
    def ping(self) -> float:
        """Round trip of a ping (s)."""
    def calibration(self) -> Dict[str, Any]:
        """GetCalibration: the finger's calibration report (rad, A)."""
    def set_telemetry(self, rate_hz: Optional[float] = None,
                      columns: Optional[Sequence[str]] = None) -> None:
        """Telemetry rate (Hz, 0 = off; None: every tick the line carries) and columns (None:
        the ones in use); a rate the line cannot carry is refused."""
    @property
    def telemetry_rate(self) -> float:
        """The telemetry rate the device was asked for (Hz; 0: off)."""
    @property
    def telemetry_columns(self) -> List[str]:
        """The telemetry columns this link carries."""
    def set_heartbeat(self, on: bool) -> None:
        """Turns the watchdog heartbeat on or off (off: fault-injection tests)."""
    @property
    def feed_queued(self) -> int:
        """Path segments the feeder has not sent yet."""
    def state(self) -> Optional[FingerState]:
        """The state from the latest telemetry (backend 'serial', t = device time, age = s
        since it arrived), or None before the first frame. Raises FingerLostError when no
        telemetry came for stale_after s (the watchdog period), DisconnectedError after a
        hang-up."""
    def last_state(self) -> Optional[FingerState]:
        """The latest telemetry's state even when the finger is lost (post-mortem)."""
    def device_stats(self) -> Dict[str, Any]:
        """The MCU's achieved loop rates (foc_rate, impedance_rate in Hz, measured on its clock
        over the last second) and its counters (rx_ok, rx_bad, rx_rejected, rx_duplicate,
        commands_applied, tx_dropped, telemetry_sent, watchdog_trips)."""
    def check(self) -> None:
        """Raises FingerLostError / DisconnectedError when the finger is gone."""
    @property
    def lost(self) -> Optional[str]:
        """None while the finger is there, else why it is lost (a sentence)."""
    @property
    def stale_after(self) -> float:
        """Seconds without telemetry after which the finger counts as lost (s): the watchdog
        period, or three telemetry periods if longer."""
    @property
    def who(self) -> str:
        """'left finger (port)' once the device said which finger it is, else the port."""
    def telemetry(self) -> Optional[Dict[str, Any]]:
        """Raw fields of the latest frame: t, host_time, seq, ack_seq, rx_ok, rx_bad, mode,
        flags, faults, trajectory_free."""
    def wait_ack(self, seq: int, timeout: float) -> FingerState:
        """Waits (timeout s) for telemetry whose ack_seq reached seq; returns that state."""
    def wait_device_time(self, t: float, timeout: float) -> None:
        """Waits (timeout s) until the device clock passes t (s)."""
    def wait_applied(self, timeout: float) -> None:
        """Waits (timeout s) until telemetry reflects every command this client had applied."""
    def start_recording(self) -> None:
        """Starts recording telemetry (the serial backend's columns)."""
    def stop_recording(self) -> Dict[str, _FloatArray]:
        """Stops recording; {'t': device time, column: values}, one row per telemetry frame."""
    def stats(self) -> Dict[str, Any]:
        """Link counters (bytes, frames, lost telemetry, re-sends, feeder)."""
    def send_raw(self, data: bytes) -> None:
        """Writes raw bytes (fault-injection tests)."""
    @property
    def finger_port(self) -> FingerPort:
        """The finger's command port: each command its message, requested over the link."""
    @property
    def last_seq(self) -> int:
        """The seq of the last command sent through finger_port (for wait_ack)."""

def serial_recording(left: SerialFinger, right: SerialFinger) -> Dict[str, _FloatArray]:
    """Stops both fingers' recordings; {'t', '<side>.t', '<side>.<column>'}."""

def serial_take_recording(left: SerialFinger, right: SerialFinger) -> Dict[str, _FloatArray]:
    """Both fingers' rows since the last take (or start); recording goes on."""

#: Telemetry flag bits by state column name: {"bit": mask, "what": sentence}.
REPORT_FLAGS: Dict[str, Dict[str, Any]]

class VirtualHand:
    """Both fingers' firmware running here on the simulated plant, one pseudo-terminal per
    finger, bytes paced to the baud rate; start() then connect to ports()."""

    def __init__(
        self,
        config: HandConfigBase,
        baud: float = 921600.0,
        latency: float = 0.0,
        drop_rate: float = 0.0,
        corrupt_rate: float = 0.0,
        realtime_factor: float = 1.0,
        seed: int = 1,
        gravity: bool = True,
        truth: Optional[HandTruth] = None,
        calibration_file: str = "",
    ) -> None:
        """baud (bit/s), latency (s), drop/corrupt rates (per byte or frame, 0..1); truth:
        the plants' hidden truth; calibration_file: the fingers' store (PATH.left/.right)."""
    def start(self) -> None:
        """Starts both fingers."""
    def stop(self) -> None:
        """Stops both fingers and closes the ptys (a client sees the device vanish)."""
    def ports(self) -> Tuple[str, str]:
        """(left, right) pseudo-terminal paths."""
    @property
    def running(self) -> bool:
        """True between start() and stop()."""
    def set_external_force(self, side: _SideLike, force: ArrayLike) -> None:
        """External fingertip force (N, finger frame)."""
    def stats(self, side: _SideLike) -> Dict[str, Any]:
        """Firmware and link counters of one finger, and its true joint angles (rad)."""

# --------------------------------------------------------------------------------------------
# Core step timings (bind_bench.cpp)
# --------------------------------------------------------------------------------------------

def bench_core_steps(n: int = 100000) -> Dict[str, float]:
    """Times n steps (1 <= n <= 1e8) each of foc_step, joint and Cartesian impedance, and
    FingerController.tick, in float and double, with std::chrono inside C++. Returns mean ns
    per step: foc_step_float_ns, foc_step_double_ns, joint_impedance_float_ns,
    joint_impedance_double_ns, cartesian_impedance_float_ns, cartesian_impedance_double_ns,
    controller_tick_float_ns, controller_tick_double_ns, plus n."""
