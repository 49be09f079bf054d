"""rig.quick_exit: the process ends without the interpreter's teardown, and only where nothing
is lost by that (atexit handlers run, output flushed, other threads waited for)."""

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def child(code: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def test_exit_handlers_run_output_is_flushed_and_the_teardown_is_skipped(tmp_path):
    marker = tmp_path / "handler-ran"
    p = child(f"""
        import atexit, sys
        from rig.quick_exit import quick_exit
        class Torn:
            def __del__(self):
                print("torn down", flush=True)
        kept = Torn()  # freed only by the interpreter's teardown
        atexit.register(lambda: open({str(marker)!r}, "w").write("yes"))
        sys.stdout.write("x" * 200_000)  # held in the pipe's buffer until flushed
        quick_exit(3)
    """)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 3, err
    assert out == "x" * 200_000  # flushed, and no "torn down": the teardown was skipped
    assert marker.read_text() == "yes"


def test_the_normal_teardown_frees_what_quick_exit_skips():
    # the same object with sys.exit: its __del__ runs (the test above could have seen it)
    p = child("""
        import sys
        class Torn:
            def __del__(self):
                print("torn down", flush=True)
        kept = Torn()
        sys.exit(0)
    """)
    out, _ = p.communicate(timeout=60)
    assert out == "torn down\n"


def test_another_running_thread_is_waited_for(tmp_path):
    # the thread ends only when the parent closes the child's stdin, after 'main done': with
    # os._exit its line would never come
    p = child("""
        import sys, threading
        from rig.quick_exit import quick_exit
        def wait_for_stdin():
            sys.stdin.read()
            print("thread done", flush=True)
        threading.Thread(target=wait_for_stdin).start()
        print("main done", flush=True)
        quick_exit(0)
    """, stdin=subprocess.PIPE)
    assert p.stdout.readline() == "main done\n"
    p.stdin.close()
    assert p.stdout.read() == "thread done\n"
    assert p.wait(timeout=60) == 0


def test_a_status_that_is_not_a_number_is_printed_as_sys_exit_does():
    p = child("""
        from rig.quick_exit import quick_exit
        quick_exit("rig: stopped")
    """)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 1 and err.strip() == "rig: stopped"


def test_the_command_line_exits_through_it_with_its_status(tmp_path):
    ok = subprocess.run([sys.executable, "-m", "rig.cli", "--help"], cwd=ROOT,
                        capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0 and "Shaker rig controller" in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "rig.cli", "check", str(tmp_path / "no.yaml")],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "no.yaml" in bad.stderr


def test_a_profiler_gets_its_figures_written(tmp_path):
    # python -m cProfile writes its file after the program returns: quick_exit must not
    # cut that off
    out = tmp_path / "p.prof"
    done = subprocess.run([sys.executable, "-m", "cProfile", "-o", str(out), "-m", "rig.cli",
                           "--help"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and out.stat().st_size > 0
