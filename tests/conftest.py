"""Shared test setup.  ``pytest.ini``'s ``pythonpath = .`` makes this checkout's ``textart_addon``
the one imported; child processes (CLI runs, bpy emulations) get the same through PYTHONPATH."""
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
os.environ["PYTHONPATH"] = os.pathsep.join(
    [ROOT] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p and p != ROOT])
