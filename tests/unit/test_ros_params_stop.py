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


def test_a_clean_up_that_hangs_is_bounded_and_names_where() -> None:
    """A node whose clean-up after the spin hangs (a CI run's estimator, in rmw's
    destroy_node) exits with CLEANUP_HUNG_STATUS within CLEANUP_LIMIT, its stacks written;
    one whose clean-up returns exits 0 and writes nothing."""
    template = textwrap.dedent("""
        import time
        from rclpy.node import Node
        from scalf_description import ros_params
        ros_params.CLEANUP_LIMIT = 0.5
        ros_params.NATIVE_STACKS_AFTER = 1.0  # after the exit: no gdb here
        class Stuck(Node):
            def destroy_node(self):
                t0 = time.monotonic()
                while time.monotonic() - t0 < HANG:
                    time.sleep(0.01)
                super().destroy_node()
        def spin(node):
            ros_params.request_stop()  # as SIGINT does: the spin returns
            ros_params.STOP.wait(5.0)
        ros_params.run_node(lambda: Stuck("stuck_cleanup"), spin, args=[])
        print("returned", flush=True)
    """)
    hung = subprocess.run([sys.executable, "-c", template.replace("HANG", "20.0")],
                          capture_output=True, text=True, timeout=60)
    from scalf_description.ros_params import CLEANUP_HUNG_STATUS
    assert hung.returncode == CLEANUP_HUNG_STATUS, (hung.returncode, hung.stderr)
    assert "returned" not in hung.stdout
    assert "most recent call first" in hung.stderr and "in destroy_node" in hung.stderr, \
        hung.stderr
    prompt = subprocess.run([sys.executable, "-c", template.replace("HANG", "0.0")],
                            capture_output=True, text=True, timeout=60)
    assert prompt.returncode == 0, prompt.stderr
    assert "returned" in prompt.stdout
    assert "most recent call first" not in prompt.stderr, prompt.stderr


def test_cleanup_hung_tells_a_middleware_hang_from_one_of_ours() -> None:
    from scalf_description.ros_params import CLEANUP_HUNG_STATUS, cleanup_hung

    cleanup = ("Timeout (0:00:02)!\nThread 0x1 (most recent call first):\n"
               '  File "rclpy/node.py", line 1965 in destroy_node\n'
               '  File "ros_params.py", line 219 in run_node\n')
    spinning = ("Timeout (0:00:03)!\nThread 0x1 (most recent call first):\n"
                '  File "estimator_node.py", line 80 in on_imu\n')
    assert cleanup_hung(CLEANUP_HUNG_STATUS, cleanup)
    assert not cleanup_hung(0, cleanup)
    assert not cleanup_hung(CLEANUP_HUNG_STATUS, spinning)
    assert not cleanup_hung(CLEANUP_HUNG_STATUS, cleanup + spinning)  # the last dump counts
    assert not cleanup_hung(CLEANUP_HUNG_STATUS, "no dump")
