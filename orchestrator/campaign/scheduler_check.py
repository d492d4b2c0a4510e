"""Is this address a Dask scheduler? Answered within :data:`ANSWER_TIMEOUT_S`, whatever is listening there.

``distributed.Client(address, timeout=...)`` waits forever on an endpoint that
accepts the connection and never answers, and fails with a traceback on one
that answers with other bytes (an HTTP server: "Unable to allocate 3.07 EiB").
:func:`check_scheduler` asks the address for its identity through Dask's own
protocol under one deadline, in a thread of its own, and accepts nothing but
a scheduler's answer.
"""

import threading

from ..errors import InputError, Problem

#: Seconds the whole check may take (connection, handshake, identity).
ANSWER_TIMEOUT_S = 15.0


def _identity(address, timeout):
    import asyncio

    from distributed.core import rpc

    async def ask():
        async with rpc(address, timeout=timeout) as remote:
            return await remote.identity()

    return asyncio.run(asyncio.wait_for(ask(), timeout))


def check_scheduler(address, option="--scheduler", timeout=ANSWER_TIMEOUT_S):
    """Raise :class:`InputError` (one problem naming ``option`` and ``address``) unless a Dask scheduler answers.

    Parameters
    ----------
    address : str
        E.g. ``tcp://host:8786``.
    option : str
        How the problem names where the address came from.
    timeout : float
        Seconds for the whole check.

    Returns
    -------
    dict
        The scheduler's identity.
    """
    answer = {}

    def ask():
        try:
            answer["identity"] = _identity(address, timeout)
        except BaseException as error:  # noqa: BLE001 - whatever came back, it is not a scheduler's answer
            answer["error"] = error

    # A daemon thread: an endpoint that holds the connection open must not hold this process at exit.
    worker = threading.Thread(target=ask, name="scheduler-check", daemon=True)
    worker.start()
    worker.join(timeout + 5.0)
    hint = ("start `dask scheduler` there and give its address, e.g. tcp://host:8786, or drop --scheduler to use "
            "local workers")
    if worker.is_alive() or isinstance(answer.get("error"), (TimeoutError,)):
        raise InputError([Problem(option, address, f"cannot connect: no Dask scheduler answered within "
                                  f"{timeout:g} s", hint)])
    if "error" in answer:
        error = answer["error"]
        text = " ".join(str(error).split())[:160] or type(error).__name__
        if isinstance(error, OSError):  # refused, unreachable, no such host
            raise InputError([Problem(option, address, f"cannot connect ({text})", hint)])
        raise InputError([Problem(option, address, f"did not answer as a Dask scheduler ({type(error).__name__}: "
                                  f"{text})", hint)])
    identity = answer.get("identity")
    if not isinstance(identity, dict) or identity.get("type") != "Scheduler":
        raise InputError([Problem(option, address, "answered, but not as a Dask scheduler", hint)])
    return identity
