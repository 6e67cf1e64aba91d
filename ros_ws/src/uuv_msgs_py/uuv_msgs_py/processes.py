"""Child processes that end with their parent (ROS-free): the launcher's nodes, the campaign's workers."""
from __future__ import annotations

import signal


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """Ask the kernel to send ``sig`` to this process when its parent dies, however it dies (``kill -9`` too).

    Call it in the child: as ``preexec_fn`` before an ``exec``, or as a
    process pool's ``initializer``. Linux's ``PR_SET_PDEATHSIG``; the nodes
    close cleanly on SIGTERM (the recorder finishes its bag). Elsewhere a no-op.
    """
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(sig))  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass
