"""SeaVis ROTV dynamics: heave, roll and pitch of a towed winged body (paper §III-A).

The model is Fossen's body-frame equation of motion (paper Eq. 1) reduced to the
three active degrees of freedom ν_a = [w, p, q] (heave, roll, pitch rates):

    M_total ν̇_a = F_CRB + F_CA − D(ν) ν + τ_lift + τ_cable + n

with the vehicle towed at the flow speed U along its body x axis (surge, sway
and yaw are constrained: u = U, v = r = 0). Every term below is named after the
paper's equation it implements; `docs/MODEL.md` lists each one and every place
where this code deviates from the printed formula, with the reason.

Sign conventions (NED, body frame x forward, y starboard, z down):

* z is depth (positive down), w the body-frame heave velocity (positive down);
* θ positive nose up, φ positive starboard down;
* a section's lift L is positive *up* (towards −z); it acts on the heave
  equation as −L, on roll as −y·(−L) and on pitch as +x·L;
* a flap deflection u is positive trailing edge up: it enters the section's
  effective angle of attack as β = α − u (paper Eqs. β_l, β_r, β_t), so a
  positive deflection reduces that section's lift;
* α = atan2(w, U) is the body-frame angle of attack. The paper writes θ for
  it, which is the same angle on a level flight path (ż = 0 ⇔ w = U tan θ);
  off a level path only α is physically right, and with θ the printed model
  is open-loop unstable (see docs/MODEL.md, deviation D1).

Everything here is SI (rad, m, s). The paper's lift law C_L = α/8 takes α in
degrees; it is converted once, in :data:`LIFT_SLOPE_PER_RAD`.
"""

import math
from dataclasses import dataclass, fields
from typing import Optional

from .parameters import param
from .errors import ParameterError, require_finite, require_non_negative, require_positive
from .units import RAD_TO_DEG

#: Paper Eq. (Lift_coefficient): C_L = α/8 with α in degrees, i.e. (180/π)/8 per radian.
LIFT_SLOPE_PER_RAD = RAD_TO_DEG / 8.0

#: Names of the integrated states, in the order of :attr:`VehicleModel.state`.
STATE_NAMES = ("x", "z", "w", "phi", "p", "theta", "q")

#: A (heave, roll, pitch) triple of generalised forces [N, N*m, N*m].
Triple = tuple[float, float, float]

#: Parameters that must be > 0, and those that must be >= 0 (:meth:`VehicleParameters.validate`).
POSITIVE_PARAMETERS = ("mass", "inertia_roll", "inertia_pitch", "water_density")
NON_NEGATIVE_PARAMETERS = (
    "added_mass_heave", "added_inertia_roll", "added_inertia_pitch",
    "area_wing_inner", "area_flap", "area_wing_outer", "area_tail",
    "damping_heave", "damping_roll", "damping_pitch",
    "damping_heave_quadratic", "damping_roll_quadratic", "damping_pitch_quadratic",
    "drag_area", "cable_arm", "flap_lateral_arm",
)


@dataclass
class VehicleParameters:
    """Physical parameters of the SeaVis ROTV (defaults: shared/reference/README.md).

    Attributes are SI: kg, kg*m^2, kg/m^3, m^2, m, N*s/m, N*m*s/rad,
    N*s^2/m^2, N*m*s^2/rad^2.
    """

    mass: float = param(29.3, "kg", "m, vehicle mass")
    added_mass_heave: float = param(87.0, "kg", "Z_wdot, heave added mass (positive number)")
    added_inertia_roll: float = param(2.3, "kg.m2", "K_pdot, roll added inertia")
    added_inertia_pitch: float = param(12.0, "kg.m2", "M_qdot, pitch added inertia")
    inertia_roll: float = param(8.0, "kg.m2", "I_x, roll moment of inertia")
    inertia_pitch: float = param(19.0, "kg.m2", "I_y, pitch moment of inertia")
    inertia_xy: float = param(-0.059, "kg.m2", "I_xy, product of inertia")
    inertia_xz: float = param(0.25, "kg.m2", "I_xz, product of inertia")
    inertia_yz: float = param(0.01255, "kg.m2", "I_yz, product of inertia")
    water_density: float = param(997.0, "kg/m3", "rho, water density")
    area_wing_inner: float = param(0.0051, "m2", "S1, fixed inner wing section area (one per wing)")
    area_flap: float = param(0.0945, "m2", "S2, forward flap section area (each flap)")
    area_wing_outer: float = param(0.0693, "m2", "S3, fixed outer wing section area (one per wing)")
    area_tail: float = param(0.044, "m2", "S4, tail elevator area (each half)")
    arm_wing_inner: float = param(0.14, "m", "d1, longitudinal arm of S1 from the centre of mass, forward positive")
    arm_flap: float = param(0.04, "m", "d2, longitudinal arm of the forward flaps")
    arm_wing_outer: float = param(-0.1, "m", "d3, longitudinal arm of S3")
    arm_tail: float = param(-0.512, "m", "d4, longitudinal arm of the tail")
    flap_lateral_arm: float = param(0.288, "m", "r1, lateral arm of each forward flap centre")
    damping_heave: float = param(4.0, "N.s/m", "Z_w, linear heave damping")
    damping_roll: float = param(3.0, "N.m.s/rad", "K_p, linear roll damping")
    damping_pitch: float = param(4.0, "N.m.s/rad", "M_q, linear pitch damping")
    damping_heave_quadratic: float = param(1.0, "N.s2/m2", "Z_w|w|, quadratic heave damping")
    damping_roll_quadratic: float = param(1.0, "N.m.s2/rad2", "K_p|p|, quadratic roll damping")
    damping_pitch_quadratic: float = param(1.0, "N.m.s2/rad2", "M_q|q|, quadratic pitch damping")
    drag_area: float = param(1.99 * 0.000657, "m2", "C_D*A, drag coefficient times frontal area")
    cable_arm: float = param(0.5, "m", "l_cable, centre of mass to tow point (our choice, see docs/MODEL.md)")

    def validate(self) -> "VehicleParameters":
        """Raise :class:`~seavis_core.errors.ParameterError` naming the first bad value."""
        for field in fields(self):
            require_finite(field.name, getattr(self, field.name))
        for name in POSITIVE_PARAMETERS:
            require_positive(name, getattr(self, name))
        for name in NON_NEGATIVE_PARAMETERS:
            require_non_negative(name, getattr(self, name))
        roll_inertia = self.inertia_roll + self.added_inertia_roll
        pitch_inertia = self.inertia_pitch + self.added_inertia_pitch
        if roll_inertia * pitch_inertia <= self.inertia_xy ** 2:
            raise ParameterError("inertia_xy", "makes the roll/pitch inertia matrix singular or indefinite")
        return self


class VehicleModel:
    """Nonlinear 3-DOF ROTV model integrated with fixed-step RK4.

    Parameters
    ----------
    params : VehicleParameters
        Physical parameters (validated on construction).
    substeps : int
        RK4 sub-steps per :meth:`step` call (≥ 1).
    depth0, theta0, phi0 : float
        Initial depth [m], pitch and roll [rad]; all rates start at zero.
    x0 : float
        Initial along-track position [m].

    Attributes
    ----------
    state : list of float
        ``[x, z, w, phi, p, theta, q]`` in m, m, m/s, rad, rad/s, rad, rad/s.
    inputs : list of float
        ``[U, delta_port, delta_stbd, delta_tail, F_heave, M_roll, M_pitch]``
        in m/s, rad, rad, rad, N, N*m, N*m; held constant during a step.
    """

    def __init__(self, params: Optional[VehicleParameters] = None, substeps: float = 1, x0: float = 0.0,
                 depth0: float = 0.0, theta0: float = 0.0, phi0: float = 0.0) -> None:
        self.params = (params or VehicleParameters()).validate()
        if int(substeps) != substeps or substeps < 1:
            raise ParameterError("substeps", f"must be a whole number >= 1, got {substeps!r}")
        self.substeps = int(substeps)
        self.state: list[float] = [float(x0), float(depth0), 0.0, float(phi0), 0.0, float(theta0), 0.0]
        self.inputs: list[float] = [0.0] * 7
        self._precompute()

    def _precompute(self) -> None:
        """Constant coefficients, so that the physics per call is scalar arithmetic only."""
        P = self.params
        half_rho_cl = 0.5 * P.water_density * LIFT_SLOPE_PER_RAD
        # Lift per unit U^2 and per radian of effective angle, summed over the
        # sections that share an angle: two fixed inner and two outer wing
        # sections (α), one flap per side (β_l, β_r), two tail halves (β_t).
        k_wing = half_rho_cl * 2.0 * (P.area_wing_inner + P.area_wing_outer)
        k_wing_pitch = half_rho_cl * 2.0 * (P.area_wing_inner * P.arm_wing_inner + P.area_wing_outer * P.arm_wing_outer)
        k_flap = half_rho_cl * P.area_flap
        k_tail = half_rho_cl * 2.0 * P.area_tail
        #: Everything :meth:`force_terms` reads, in one tuple (one unpacking per call).
        self._force_coefficients = (
            k_wing, k_flap, k_tail, k_wing_pitch, P.flap_lateral_arm, P.arm_flap, P.arm_tail,
            P.damping_heave, P.damping_heave_quadratic, P.damping_roll, P.damping_roll_quadratic,
            P.damping_pitch, P.damping_pitch_quadratic, P.mass, P.inertia_xz, P.inertia_yz, P.added_mass_heave,
            0.5 * P.water_density * P.drag_area, P.cable_arm,
        )
        # Paper Eq. (Total_mass) restricted to [w, p, q]: heave decoupled, roll/pitch coupled by I_xy;
        # the symmetric 2x2 roll/pitch block inverted in closed form (entries 11, 12, 22).
        a = P.inertia_roll + P.added_inertia_roll
        d = P.inertia_pitch + P.added_inertia_pitch
        b = -P.inertia_xy
        det = a * d - b * b
        self._inverse_mass = (1.0 / (P.mass + P.added_mass_heave), d / det, -b / det, a / det)

    # -- physics: the one source ---------------------------------------------
    def force_terms(self, w: float, phi: float, p: float, theta: float, q: float, U: float,
                    delta_port: float, delta_stbd: float, delta_tail: float
                    ) -> tuple[Triple, Triple, Triple, float, float]:
        """The generalised forces on the active DOFs [w, p, q], term by term (paper Eq. 1).

        The only place the vehicle's forces and moments are written: :meth:`derivatives`,
        :meth:`step` and :meth:`outputs` sum these terms, and :meth:`generalised_forces`
        shows them by name. A variant of the model (e.g. the printed paper's lift, see
        docs/MODEL.md) overrides this method, and everything else follows it.

        Parameters
        ----------
        w, p, q : float
            Body-frame heave velocity [m/s], roll and pitch rates [rad/s].
        phi, theta : float
            Roll and pitch angles [rad] (no force depends on φ; it is here for variants).
        U : float
            Flow speed along the body x axis [m/s].
        delta_port, delta_stbd, delta_tail : float
            Flap deflections u1, u2, u3 [rad], trailing edge up positive.

        Returns
        -------
        tuple
            ``(lift, damping, coriolis_rigid_body, M_munk, M_cable)``: the first three
            ``(Z, K, M)`` triples [N, N*m, N*m] (heave force, roll and pitch moments), the
            last two pitch moments [N*m] (they have no heave or roll part).
        """
        (k_wing, k_flap, k_tail, k_wing_pitch, r1, d2, d4, Z_w, Z_ww, K_p, K_pp, M_q, M_qq, m, I_xz, I_yz, Z_wdot,
         half_rho_cda, l_cable) = self._force_coefficients
        U2 = U * U

        # Lift, positive up (Eqs. Lift_force, Lift_coefficient with C_L = α/8 in degrees), and the
        # sections' effective angles β_l = α − u1, β_r = α − u2, β_t = α − u3. The angle of attack is
        # the body-frame α = atan2(w, U); the paper's θ is the same angle on a level path (deviation D1).
        alpha = math.atan2(w, U)
        L_wing = k_wing * U2 * alpha
        L_port = k_flap * U2 * (alpha - delta_port)
        L_stbd = k_flap * U2 * (alpha - delta_stbd)
        L_tail = k_tail * U2 * (alpha - delta_tail)
        # τ_heave, τ_roll, τ_pitch lift terms: lift acts as −L in heave, r1·(L_port − L_stbd) in roll, x·L in pitch.
        lift = (-(L_wing + L_port + L_stbd + L_tail),
                r1 * (L_port - L_stbd),
                k_wing_pitch * U2 * alpha + d2 * (L_port + L_stbd) + d4 * L_tail)

        # Eq. (Damping matrix): linear plus quadratic, opposing the motion.
        damping = (-(Z_w + Z_ww * abs(w)) * w,
                   -(K_p + K_pp * abs(p)) * p,
                   -(M_q + M_qq * abs(q)) * q)

        # Eq. (Reduced_force_Coriolis_RB) derived again for ν = [U, 0, w, p, q, 0] (deviations D3, D5):
        # heave m·U·q from m(ẇ − U q) = Z, roll/pitch the components of −ω × (I ω).
        I_omega = I_xz * p + I_yz * q
        coriolis_rigid_body = (m * U * q, q * I_omega, -p * I_omega)

        # Eq. (Force_Coriolis_A): the Munk moment Z_ẇ·w·U, destabilising, in pitch only (D6).
        M_munk = Z_wdot * w * U

        # Eqs. (Restoring moment, drag equation): M_cable = −F_drag·sin θ·l_cable, restoring (D4, D9).
        M_cable = -half_rho_cda * U2 * math.sin(theta) * l_cable

        return lift, damping, coriolis_rigid_body, M_munk, M_cable

    def generalised_forces(self, w: float, phi: float, p: float, theta: float, q: float, U: float,
                           delta_port: float, delta_stbd: float, delta_tail: float,
                           F_heave: float = 0.0, M_roll: float = 0.0, M_pitch: float = 0.0) -> dict[str, Triple]:
        """The terms of :meth:`force_terms` by name, each a (heave, roll, pitch) triple [N, N*m, N*m].

        For inspection and tests (arguments as in :meth:`force_terms`, plus the disturbance
        generalised force n [N, N*m, N*m]); the sum of the terms is what :meth:`derivatives` uses.

        Returns
        -------
        dict
            ``lift``, ``damping``, ``coriolis_rigid_body``, ``coriolis_added_mass``, ``cable``,
            ``disturbance``.
        """
        lift, damping, coriolis_rigid_body, M_munk, M_cable = self.force_terms(
            w, phi, p, theta, q, U, delta_port, delta_stbd, delta_tail)
        return {
            "lift": lift,
            "damping": damping,
            "coriolis_rigid_body": coriolis_rigid_body,
            "coriolis_added_mass": (0.0, 0.0, M_munk),
            "cable": (0.0, 0.0, M_cable),
            "disturbance": (F_heave, M_roll, M_pitch),
        }

    def disturbance_forces(self, F_heave: float, M_roll: float, M_pitch: float,
                           a_heave: float, alpha_roll: float, alpha_pitch: float) -> Triple:
        """Disturbance forces plus the forces that give the disturbance accelerations, ``(Z, K, M)``.

        The reference added its disturbance draws to the accelerations of its model
        (``seavis_core.environment``, acceleration reading). Here they enter as the generalised
        forces ``M_total·[a_heave, α_roll, α_pitch]``, so that ẇ, ṗ, q̇ grow by exactly those
        accelerations whatever the state. With all three accelerations zero the forces are
        returned as they are (bit for bit: no ``+ 0.0`` on a result that may be −0.0).

        Parameters
        ----------
        F_heave, M_roll, M_pitch : float
            Disturbance heave force [N] (down positive), roll and pitch moments [N·m].
        a_heave, alpha_roll, alpha_pitch : float
            Disturbance heave acceleration [m/s²], roll and pitch angular accelerations [rad/s²].

        Returns
        -------
        tuple of float
            ``(F_heave, M_roll, M_pitch)`` to use as the model's disturbance inputs [N, N·m, N·m].
        """
        if a_heave == 0.0 and alpha_roll == 0.0 and alpha_pitch == 0.0:
            return F_heave, M_roll, M_pitch
        P = self.params
        roll_inertia = P.inertia_roll + P.added_inertia_roll
        pitch_inertia = P.inertia_pitch + P.added_inertia_pitch
        coupling = -P.inertia_xy
        return (F_heave + (P.mass + P.added_mass_heave) * a_heave,
                M_roll + roll_inertia * alpha_roll + coupling * alpha_pitch,
                M_pitch + coupling * alpha_roll + pitch_inertia * alpha_pitch)

    def derivatives(self, state: list[float], inputs: list[float]) -> tuple[float, ...]:
        """Time derivative of ``state`` for the held ``inputs`` (see class attributes).

        Returns
        -------
        tuple of float
            ``(ẋ, ż, ẇ, φ̇, ṗ, θ̇, q̇)`` [m/s, m/s, m/s^2, rad/s, rad/s^2, rad/s, rad/s^2] and,
            last, the body-frame heave acceleration ``a_z = ẇ − U q`` felt by an IMU [m/s^2].
        """
        _, _, w, phi, p, theta, q = state
        return self._rates(w, phi, p, theta, q, *inputs)

    def _rates(self, w: float, phi: float, p: float, theta: float, q: float, U: float, delta_port: float,
               delta_stbd: float, delta_tail: float, F_heave: float, M_roll: float, M_pitch: float
               ) -> tuple[float, float, float, float, float, float, float, float]:
        """:meth:`derivatives` on scalars (the form :meth:`step` calls)."""
        (Z_lift, K_lift, M_lift), (Z_damping, K_damping, M_damping), (Z_coriolis, K_coriolis, M_coriolis), \
            M_munk, M_cable = self.force_terms(w, phi, p, theta, q, U, delta_port, delta_stbd, delta_tail)
        # τ of paper Eq. 1 on [w, p, q], with the disturbance n of §V-C.
        Z = Z_lift + Z_damping + Z_coriolis + F_heave
        K = K_lift + K_damping + K_coriolis + M_roll
        M = M_lift + M_damping + M_coriolis + M_munk + M_cable + M_pitch
        # M_total ν̇_a = τ (Eq. Total_mass).
        inv_heave_mass, i11, i12, i22 = self._inverse_mass
        w_dot = Z * inv_heave_mass
        p_dot = i11 * K + i12 * M
        q_dot = i12 * K + i22 * M
        # Kinematics η̇ = J(η)ν for ν = [U, 0, w, p, q, 0] (Fossen), NED, z down (D8).
        sin_theta, cos_theta = math.sin(theta), math.cos(theta)
        sin_phi, cos_phi = math.sin(phi), math.cos(phi)
        return (U * cos_theta + w * cos_phi * sin_theta,
                -U * sin_theta + w * cos_phi * cos_theta,
                w_dot,
                p + q * sin_phi * math.tan(theta),
                p_dot,
                q * cos_phi,
                q_dot,
                w_dot - U * q)

    # -- integration ---------------------------------------------------------
    def step(self, dt: float) -> list[float]:
        """Advance :attr:`state` by ``dt`` seconds with RK4 sub-steps, inputs held.

        Classical RK4 written out on the seven scalars (no lists per stage); each update is
        ``s + h/6·(k1 + 2 k2 + 2 k3 + k4)`` as in the vector form, so the result is the same
        to the last bit (tests/test_fast_paths.py checks it against a list-based RK4).

        Parameters
        ----------
        dt : float
            Step [s].

        Returns
        -------
        list of float
            The new :attr:`state`.
        """
        h = dt / self.substeps
        half = 0.5 * h
        sixth = h / 6.0
        U, d_port, d_stbd, d_tail, F_heave, M_roll, M_pitch = self.inputs
        x, z, w, phi, p, theta, q = self.state
        for _ in range(self.substeps):
            a = self._rates(w, phi, p, theta, q, U, d_port, d_stbd, d_tail, F_heave, M_roll, M_pitch)
            b = self._rates(w + half * a[2], phi + half * a[3], p + half * a[4], theta + half * a[5], q + half * a[6],
                            U, d_port, d_stbd, d_tail, F_heave, M_roll, M_pitch)
            c = self._rates(w + half * b[2], phi + half * b[3], p + half * b[4], theta + half * b[5], q + half * b[6],
                            U, d_port, d_stbd, d_tail, F_heave, M_roll, M_pitch)
            d = self._rates(w + h * c[2], phi + h * c[3], p + h * c[4], theta + h * c[5], q + h * c[6],
                            U, d_port, d_stbd, d_tail, F_heave, M_roll, M_pitch)
            x = x + sixth * (a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0])
            z = z + sixth * (a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1])
            w = w + sixth * (a[2] + 2.0 * b[2] + 2.0 * c[2] + d[2])
            phi = phi + sixth * (a[3] + 2.0 * b[3] + 2.0 * c[3] + d[3])
            p = p + sixth * (a[4] + 2.0 * b[4] + 2.0 * c[4] + d[4])
            theta = theta + sixth * (a[5] + 2.0 * b[5] + 2.0 * c[5] + d[5])
            q = q + sixth * (a[6] + 2.0 * b[6] + 2.0 * c[6] + d[6])
        s = [x, z, w, phi, p, theta, q]
        self.state = s
        return s

    def outputs(self) -> tuple[float, float]:
        """Derived outputs at the current state and inputs: ``(z_dot, a_z)`` [m/s, m/s^2]."""
        _, _, w, phi, p, theta, q = self.state
        U, d_port, d_stbd, d_tail, F_heave, M_roll, M_pitch = self.inputs
        d = self._rates(w, phi, p, theta, q, U, d_port, d_stbd, d_tail, F_heave, M_roll, M_pitch)
        return d[1], d[7]

    def kinetic_energy(self) -> float:
        """½ ν_aᵀ M_total ν_a [J] of the active DOFs (rigid body plus added mass)."""
        P = self.params
        _, _, w, _, p, _, q = self.state
        a = P.inertia_roll + P.added_inertia_roll
        d = P.inertia_pitch + P.added_inertia_pitch
        return 0.5 * ((P.mass + P.added_mass_heave) * w * w + a * p * p + d * q * q - 2.0 * P.inertia_xy * p * q)
