"""For the tests that send a real Ctrl-C (SIGINT) to a real process."""

import signal


def take_ctrl_c():
    """``preexec_fn`` of such a child: SIGINT at its default disposition, whatever the
    test runner inherited. A shell starts a background job with SIGINT ignored, a child
    inherits that, and Python then installs no KeyboardInterrupt handler: the app would
    run to its end and exit 0."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
