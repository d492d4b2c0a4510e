"""Nonlinear against linear tail-flap step responses: how far the linearisation holds.

For each tow speed U, the same tail-flap step (scaled with 1/U^2, so that it
asks for the same lift at every speed) is applied from level trim to the
nonlinear vehicle core (``seavis_core.vehicle.VehicleModel``, its own RK4) and
to the linear model ``A(U), B(U)`` of ``linearise`` (RK4 with the same step).
The paper's linearisation figure and table are drawn from these responses.

Usage::

    PYTHONPATH=components python -m seavis_design.linearisation_check --out FILE.json

writes ``{"responses": [...]}``, one entry per speed with the keys of
:func:`linearisation_responses`; arrays as lists of floats and the eigenvalues
as ``[[re, im], ...]``.
"""

import argparse
import json

import numpy as np

from seavis_core.units import DEG
from seavis_core.vehicle import VehicleModel

from .linearise import linearise

#: Tail-flap step at 1 m/s [deg]; scaled with 1/U^2 (the same lift at every speed).
LINEAR_STEP_DEG_AT_1 = 0.1
#: Tow speeds of the check [m/s].
LINEAR_SPEEDS = (1.0, 3.0, 5.0)
#: Length of each response [s].
LINEAR_DURATION = 4.0
#: RK4 step of both the nonlinear and the linear integration [s].
LINEAR_DT = 0.005


def linearisation_responses(speeds=LINEAR_SPEEDS, duration=LINEAR_DURATION, dt=LINEAR_DT):
    """Nonlinear (RK4 on the vehicle core) against linear (RK4 on A(U), B(U)) tail-flap step responses.

    Parameters
    ----------
    speeds : sequence of float
        Tow speeds U [m/s].
    duration : float
        Length of each response [s].
    dt : float
        RK4 step of both integrations [s].

    Returns
    -------
    list of dict
        One dict per speed: ``U`` [m/s], ``delta`` (the tail-flap step) [rad], ``t`` [s],
        ``z`` [m] / ``theta`` [rad] (nonlinear) and ``z_lin`` / ``theta_lin`` (linear) as arrays,
        ``z_error`` / ``theta_error`` (max difference over max nonlinear magnitude, dimensionless)
        and ``eigenvalues`` (of A [1/s], complex array).
    """
    results = []
    for U in speeds:
        delta = LINEAR_STEP_DEG_AT_1 * DEG / U ** 2
        model = VehicleModel()
        model.inputs = [U, 0.0, 0.0, delta, 0.0, 0.0, 0.0]
        A, B = linearise(U)
        u = np.array([0.0, 0.0, delta])
        x = np.zeros(6)
        steps = int(round(duration / dt))
        out = np.zeros((steps + 1, 4))
        for k in range(1, steps + 1):
            model.step(dt)
            k1 = A @ x + B @ u
            k2 = A @ (x + 0.5 * dt * k1) + B @ u
            k3 = A @ (x + 0.5 * dt * k2) + B @ u
            k4 = A @ (x + dt * k3) + B @ u
            x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            out[k] = (model.state[1], model.state[5], x[0], x[4])
        t = np.arange(steps + 1) * dt
        entry = {"U": U, "delta": delta, "t": t, "z": out[:, 0], "theta": out[:, 1], "z_lin": out[:, 2],
                 "theta_lin": out[:, 3], "eigenvalues": np.linalg.eigvals(A)}
        for name in ("z", "theta"):
            scale = np.max(np.abs(entry[name]))
            entry[f"{name}_error"] = float(np.max(np.abs(entry[name] - entry[f"{name}_lin"])) / scale) if scale else 0.0
        results.append(entry)
    return results


def to_json(responses):
    """The responses as JSON-ready dicts: arrays as lists of floats, eigenvalues as ``[[re, im], ...]``.

    Parameters
    ----------
    responses : list of dict
        As returned by :func:`linearisation_responses`.

    Returns
    -------
    list of dict
        The same keys; every value a float, a list of floats or (eigenvalues) a list of
        ``[re, im]`` pairs [1/s].
    """
    entries = []
    for entry in responses:
        out = {}
        for key, value in entry.items():
            if key == "eigenvalues":
                out[key] = [[float(v.real), float(v.imag)] for v in np.asarray(value, dtype=complex)]
            elif isinstance(value, np.ndarray):
                out[key] = [float(v) for v in value]
            else:
                out[key] = float(value)
        entries.append(out)
    return entries


def main(argv=None):
    """Write the linearisation responses to ``--out`` as JSON (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="JSON file to write")
    args = parser.parse_args(argv)
    with open(args.out, "w", encoding="utf-8") as stream:
        json.dump({"responses": to_json(linearisation_responses())}, stream)
        stream.write("\n")


if __name__ == "__main__":
    main()
