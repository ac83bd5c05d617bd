"""run_node's stop handling: a node still alive after a stop request names where it hangs."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def test_a_stop_that_does_not_end_the_process_dumps_every_thread() -> None:
    script = textwrap.dedent("""
        import time
        from scalf_description import ros_params
        ros_params.STOP_DUMP_AFTER = 0.2
        ros_params.request_stop()
        def stuck_in_shutdown():
            time.sleep(1.0)
        stuck_in_shutdown()
        print("after", flush=True)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=30)
    assert out.returncode == 0, out.stderr
    assert "after" in out.stdout, "the process went on after the dump"
    assert "most recent call first" in out.stderr, out.stderr
    assert "stuck_in_shutdown" in out.stderr, out.stderr


def test_a_prompt_exit_dumps_nothing() -> None:
    script = textwrap.dedent("""
        from scalf_description import ros_params
        ros_params.STOP_DUMP_AFTER = 0.5
        ros_params.request_stop()
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=30)
    assert out.returncode == 0, out.stderr
    assert "most recent call first" not in out.stderr, out.stderr


def test_a_stop_signal_inside_a_futures_lock_does_not_deadlock() -> None:
    """The signal can arrive while the main thread holds the lock of the future spin_events
    waits on (spin_until_future_complete adds and removes a done callback under it): a CI
    run's planner hung for ever there, the handler's set_result waiting on that lock. The
    stop must still end the wait once the lock is let go."""
    script = textwrap.dedent("""
        import os, signal, time
        from rclpy.task import Future
        from scalf_description import ros_params
        signal.signal(signal.SIGINT, ros_params.request_stop)
        fut = Future()
        ros_params._SPINNING.append(fut)
        with fut._lock:  # where remove_done_callback is when the signal comes
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)  # the handler runs here, the lock held
            print("handler returned", flush=True)
        deadline = time.monotonic() + 5.0
        while not fut.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        print("stopped" if fut.done() and ros_params.STOP.is_set() else "not stopped",
              flush=True)
    """)
    try:
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             timeout=20)
    except subprocess.TimeoutExpired as exc:
        raise AssertionError(f"deadlocked in the signal handler: {exc.stdout!r}") from None
    assert out.returncode == 0, out.stderr
    assert "handler returned" in out.stdout and "stopped" in out.stdout.splitlines()[-1], \
        out.stdout + out.stderr
