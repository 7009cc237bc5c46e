"""The background runs of test_blender34.py and test_blender_lts.py (conftest.py starts
them when collection ends and stops them when the session ends)."""
import shutil


def stop(run, folder_key):
    """Kill ``run["proc"]`` if it still runs and remove the folder ``run[folder_key]``."""
    proc = run.get("proc")
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.communicate()
    if folder_key in run:
        shutil.rmtree(run[folder_key], ignore_errors=True)
