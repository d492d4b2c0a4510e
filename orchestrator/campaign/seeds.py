"""Replicate seeds: the seed of one parameter in one replicate, from a hash.

Replicate ``k`` of a campaign sets each seed parameter ``instance.param`` to::

    derive_seed(namespace, base, k, "instance.param")
        = first 4 bytes, big-endian, of SHA-256("{namespace}/{base}/{k}/{instance.param}")

a whole number in ``[0, 2**32)``. It depends on the namespace, the base seed,
the replicate index and the parameter name only, not on the case index, the
system, the grid point, the worker or the completion order. So every system
and grid point of a campaign sees the same random inputs in replicate ``k``
(common random numbers), and two seed parameters of one replicate get
unrelated values.

The namespace is the application's
(:meth:`~orchestrator.run.application.GenericApplication.campaign_seed_namespace`):
it is part of every derived seed, so an application keeps its own for good.
"""

import hashlib
import struct

#: Name of the parameters varied per replicate when none are named.
SEED_PARAMETER = "seed"


def derive_seed(namespace, base_seed, replicate, target):
    """The seed of parameter ``target`` in replicate ``replicate`` (see the module doc).

    Parameters
    ----------
    namespace : str
        The campaign's seed namespace.
    base_seed : int
    replicate : int
        Replicate index ``k = 0 … N−1``.
    target : str
        ``"instance.param"``.

    Returns
    -------
    int
        In ``[0, 2**32)``.
    """
    text = f"{namespace}/{int(base_seed)}/{int(replicate)}/{target}".encode()  # str.encode: always UTF-8
    (seed,) = struct.unpack(">I", hashlib.sha256(text).digest()[:4])  # 4 bytes, big-endian, unsigned
    return seed


def seed_derivation(namespace):
    """The rule of :func:`derive_seed` as text, for ``campaign.json``."""
    return f"sha256('{namespace}/{{base_seed}}/{{seed_index}}/{{instance.param}}')[:4] big-endian"
