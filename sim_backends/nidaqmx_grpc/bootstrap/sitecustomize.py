"""Python runs this at start-up when this folder is on PYTHONPATH (`site` imports it).

`rig sim-daq run` puts the folder first on the child's PYTHONPATH and sets
RIG_SIM_DAQ_ADDRESS, so an unchanged nidaqmx program talks to the simulated USB-6361.
A sitecustomize that this one shadows (a distribution's or a virtualenv's) still runs.
"""

import importlib.machinery
import importlib.util
import os
import sys

import rig_sim_daq_client  # this folder is on sys.path: that is how we got here

_HERE = os.path.dirname(os.path.abspath(__file__))


def _run_shadowed_sitecustomize() -> None:
    others = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]
    spec = importlib.machinery.PathFinder.find_spec("sitecustomize", others)
    if spec is not None and spec.loader is not None:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)


rig_sim_daq_client.install()
_run_shadowed_sitecustomize()
