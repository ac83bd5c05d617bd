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
