"""The reference implementation's linear plant: the simulation behind the paper's published figures.

This is **not physics**. It is the hand-written linear model of the paper's
reference implementation (``shared/reference/README.md``, "The reference's
linear model"), run as that implementation ran it: as the plant itself,

    x' = A(U) x + B(U) δ + n,

in the reference's degree units, with

    x = [h, ḣ, φ, φ̇, ϑ, ϑ̇]   (m, m/s, deg, deg/s, deg, deg/s),   δ = [δ_port, δ_stbd, δ_tail] (deg),

where ``h`` is the height (up positive), φ the roll and ϑ the pitch angle,
``δ`` the servos' actual deflections and ``n`` the disturbance accelerations
(the reference added its disturbance draws to these accelerations).

The README calls ϑ "−pitch". The signs of A and B fix what it is in our
convention: ϑ > 0 makes the vehicle climb (A[1][4] = +0.228 U² ≈ the +327/rad
of our linearised physical model at 5 m/s) and a tail deflection trailing
edge up raises ϑ (as it raises our θ), so ϑ is our θ, nose up positive, in
degrees. Likewise φ is ours (a port flap trailing edge up rolls to port,
φ < 0) and h = −z.

How the angular rows are read (``angular_rows``)
    ``"as written"``: the rows as printed, φ̈ = row 4 · [x; δ] and ϑ̈ = row 6 ·
    [x; δ] in deg/s². ``"as simulated"``: as the reference's final script ran
    them. It computed x' = A x + B δ in these degree units and handed the
    roll and pitch accelerations to its simulator, which read the deg/s² as
    rad/s² and reported the angles back in degrees; so the plant behind the
    published figures has rows 4 and 6 multiplied by 180/π, while the heave
    row is as written (shared/reference/README.md, "How the reference
    simulated it"; docs/MODEL.md §6). The disturbance accelerations are
    added after that reading, as the script added them.

Everything outside this module is SI: inputs and outputs are converted here,
once, at the boundary (:meth:`ReferencePlant.set_inputs`,
:meth:`ReferencePlant.outputs`). The state integrates with classic RK4 over
each communication step, inputs and U held (the reference integrated at
200 Hz too). Along track the vehicle moves at the tow speed, x' = U, unless
it is ``stationary`` (x' = 0: the reference's gain-scheduling script held the
vehicle at one x while U varied, so U enters only A(U) and B(U) there).
"""

from .errors import ParameterError, require_positive
from .units import DEG, RAD_TO_DEG

#: Names of the integrated states, in the order of :attr:`ReferencePlant.state`.
STATE_NAMES = ("x", "height", "height_rate", "roll_deg", "roll_rate_deg", "pitch_deg", "pitch_rate_deg")

#: Default inertias that turn the ICD's disturbance forces into the accelerations this plant takes
#: (m + Z_ẇ, I_x + K_ṗ, I_y + M_q̇ of the reference vehicle) [kg, kg·m², kg·m²].
HEAVE_INERTIA = 29.3 + 87.0
ROLL_INERTIA = 8.0 + 2.3
PITCH_INERTIA = 19.0 + 12.0


def reference_matrices(U):
    """The reference's A(U) (6×6) and B(U) (6×3) as written, in its degree units.

    Parameters
    ----------
    U : float
        Flow speed along the body x axis [m/s].

    Returns
    -------
    A, B : list of list of float
        State order ``[h, ḣ, φ, φ̇, ϑ, ϑ̇]``, input order ``[port, starboard, tail]``.
    """
    U2 = U * U
    A = [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
         [0.0, -0.0344, 0.0, 0.0, 0.228 * U2, -0.252 * U],
         [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
         [0.0, -0.019 * U, 0.0, -0.345, 0.000683 * U2, 0.000875],
         [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
         [0.0, 2.81 * U, 0.0, 0.000554, -0.101 * U2, -0.129]]
    B = [[0.0, 0.0, 0.0],
         [-0.0506 * U2, -0.0506 * U2, -0.0471 * U2],
         [0.0, 0.0, 0.0],
         [-0.195 * U2, 0.195 * U2, -0.000614 * U2],
         [0.0, 0.0, 0.0],
         [-0.00723 * U2, -0.00797 * U2, 0.0906 * U2]]
    return A, B


#: Values of ``angular_rows`` and the factor each puts on the roll and pitch acceleration rows (module docstring).
ANGULAR_ROW_FACTORS = {"as written": 1.0, "as simulated": RAD_TO_DEG}


def angular_row_factor(angular_rows):
    """The factor on the roll and pitch acceleration rows for ``angular_rows`` (module docstring).

    Raises
    ------
    ParameterError
        ``angular_rows`` is not ``"as written"`` or ``"as simulated"``.
    """
    if angular_rows not in ANGULAR_ROW_FACTORS:
        raise ParameterError("angular_rows", f"must be one of {', '.join(map(repr, ANGULAR_ROW_FACTORS))}, "
                                             f"got {angular_rows!r}")
    return ANGULAR_ROW_FACTORS[angular_rows]


def read_rows(A, B, factor):
    """``(A, B)`` with the roll and pitch acceleration rows (4 and 6) multiplied by ``factor``."""
    A = [list(row) for row in A]
    B = [list(row) for row in B]
    for i in (3, 5):
        A[i] = [factor * a for a in A[i]]
        B[i] = [factor * b for b in B[i]]
    return A, B


def _rates(A, B, x, u, n):
    """x' = A x + B u + n, the state's time derivative (degree units)."""
    return [sum(a * s for a, s in zip(row_a, x)) + sum(b * v for b, v in zip(row_b, u)) + disturbance
            for row_a, row_b, disturbance in zip(A, B, n)]


class ReferencePlant:
    """The reference's linear plant, integrated with RK4; SI at its boundary.

    Parameters
    ----------
    x0, depth0 : float
        Initial along-track position and depth [m] (level, at rest in heave, roll and pitch).
    heave_inertia, roll_inertia, pitch_inertia : float
        [kg, kg·m², kg·m²]: a disturbance *force* or *moment* input is divided by these to give
        the acceleration the plant takes (the disturbance *acceleration* inputs are taken as they are).
    angular_rows : str
        ``"as written"`` (default) or ``"as simulated"``: how the roll and pitch rows are read
        (module docstring).
    stationary : bool
        True: the vehicle does not move along track (x' = 0); U still sets A(U), B(U).

    Attributes
    ----------
    state : list of float
        ``[x, h, ḣ, φ, φ̇, ϑ, ϑ̇]`` in m, m, m/s, deg, deg/s, deg, deg/s.
    """

    def __init__(self, x0=0.0, depth0=0.0, heave_inertia=HEAVE_INERTIA, roll_inertia=ROLL_INERTIA,
                 pitch_inertia=PITCH_INERTIA, angular_rows="as written", stationary=False):
        self.state = [x0, -depth0, 0.0, 0.0, 0.0, 0.0, 0.0]
        if not isinstance(stationary, bool):
            raise ParameterError("stationary", f"must be a Boolean, got {stationary!r}")
        self.stationary = stationary
        self.row_factor = angular_row_factor(angular_rows)
        self._matrices_speed = None  # the U that _matrices are of (matrices())
        self._matrices = None
        self.inertia = (require_positive("heave_inertia", heave_inertia),
                        require_positive("roll_inertia", roll_inertia),
                        require_positive("pitch_inertia", pitch_inertia))
        self.U = 0.0
        self.deflections_deg = [0.0, 0.0, 0.0]
        self.disturbance = [0.0] * 6

    def set_inputs(self, U, delta_port, delta_stbd, delta_tail, forces=(0.0, 0.0, 0.0),
                   accelerations=(0.0, 0.0, 0.0)):
        """Take the inputs of the next step, SI.

        Parameters
        ----------
        U : float
            Tow speed [m/s].
        delta_port, delta_stbd, delta_tail : float
            Actual flap deflections [rad], trailing edge up positive.
        forces : tuple of float
            Disturbance heave force (down positive) [N], roll and pitch moments [N·m].
        accelerations : tuple of float
            Disturbance heave acceleration (down positive) [m/s²], roll and pitch angular
            accelerations [rad/s²].
        """
        heave_inertia, roll_inertia, pitch_inertia = self.inertia
        F_heave, M_roll, M_pitch = forces
        a_heave, alpha_roll, alpha_pitch = accelerations
        self.U = U
        self.deflections_deg = [delta_port * RAD_TO_DEG, delta_stbd * RAD_TO_DEG, delta_tail * RAD_TO_DEG]
        self.disturbance = [0.0, -(a_heave + F_heave / heave_inertia),  # heave down positive; h is up
                            0.0, (alpha_roll + M_roll / roll_inertia) * RAD_TO_DEG,
                            0.0, (alpha_pitch + M_pitch / pitch_inertia) * RAD_TO_DEG]

    def matrices(self):
        """A(U), B(U) at the current speed with the angular rows read as :attr:`row_factor` says.

        Computed again only when U changes (``step`` and ``outputs`` both need them every tick, and U is
        constant after the speed ramp); not to be modified by the caller.
        """
        if self._matrices_speed != self.U:
            A, B = reference_matrices(self.U)
            self._matrices = read_rows(A, B, self.row_factor) if self.row_factor != 1.0 else (A, B)
            self._matrices_speed = self.U
        return self._matrices

    def step(self, dt):
        """Advance the state by ``dt`` seconds (RK4, inputs held)."""
        A, B = self.matrices()
        u, n = self.deflections_deg, self.disturbance
        x = self.state[1:]
        k1 = _rates(A, B, x, u, n)
        k2 = _rates(A, B, [s + 0.5 * dt * k for s, k in zip(x, k1)], u, n)
        k3 = _rates(A, B, [s + 0.5 * dt * k for s, k in zip(x, k2)], u, n)
        k4 = _rates(A, B, [s + dt * k for s, k in zip(x, k3)], u, n)
        x = [s + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d) for s, a, b, c, d in zip(x, k1, k2, k3, k4)]
        self.state = [self.state[0] if self.stationary else self.state[0] + self.U * dt] + x

    def outputs(self):
        """The ICD's vehicle outputs, SI.

        Returns
        -------
        dict
            ``x``, ``z`` (depth, down positive), ``z_dot``, ``w`` (body heave velocity, linearised
            kinematics ż = w − U θ), ``phi``, ``theta``, ``p``, ``q`` (rad, rad/s) and ``a_z`` (the
            heave acceleration an IMU feels, here z̈ = −ḧ at the current state and inputs).
        """
        x, h, h_rate, roll, roll_rate, pitch, pitch_rate = self.state
        A, B = self.matrices()
        h_acceleration = _rates(A, B, self.state[1:], self.deflections_deg, self.disturbance)[1]
        theta = pitch * DEG
        return {"x": x, "z": -h, "z_dot": -h_rate, "w": -h_rate + self.U * theta, "phi": roll * DEG,
                "theta": theta, "p": roll_rate * DEG, "q": pitch_rate * DEG, "a_z": -h_acceleration}

