"""rps.utilities.* re-export the generation that TWIN_RPS_API picks, with the
testbed modules' star-import namespaces. Each case runs in a fresh interpreter."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

PROBE = r"""
import json, sys
out = {}
for name in ("controllers", "transformations", "graph", "misc", "sensors"):
    ns = {}
    try:
        exec(f"from rps.utilities.{name} import *", ns)
    except ImportError as e:
        out[name] = {"error": str(e)}
        continue
    ns.pop("__builtins__")
    out[name] = {"names": sorted(ns), "module_of": {k: getattr(v, "__module__", None) for k, v in ns.items()
                                                    if callable(v) and k.startswith(("create", "cycle", "generate"))}}
import numpy, matplotlib.pyplot
ns = {}
exec("from rps.utilities.misc import *", ns)
out["np_is_numpy"] = ns["np"] is numpy
out["plt_is_pyplot"] = ns.get("plt") is matplotlib.pyplot
print(json.dumps(out))
"""

V2_NAMES = {
    "controllers": ["create_pose_controller_clf", "create_pose_controller_hybrid", "create_pose_parking_controller_clf",
                    "create_pose_parking_controller_hybrid", "create_si_position_controller",
                    "create_si_to_uni_dynamics", "create_si_to_uni_dynamics_with_backwards_motion",
                    "create_si_to_uni_mapping", "create_uni_position_controller", "create_uni_to_si_mapping", "np"],
    "transformations": ["create_si_to_uni_dynamics", "create_si_to_uni_dynamics_with_backwards_motion",
                        "create_si_to_uni_mapping", "create_uni_to_si_mapping", "np"],
    "graph": ["completeGL", "cycleGL", "delta_disk_neighbors", "lineGL", "np", "randomGL", "random_connectedGL",
              "topological_neighbors"],
    "misc": ["ARobotarium", "NDArray", "create_at_pose", "create_at_position", "datetime", "determine_font_size",
             "generate_initial_poses", "generate_random_poses", "generate_random_positions", "np", "random",
             "rotation_matrix", "unique_filename"],
    "sensors": ["NDArray", "np", "simulate_distance_sensors", "simulate_distance_sensors_without_robots"],
}
V1_NAMES = {
    "controllers": ["create_clf_unicycle_pose_controller", "create_clf_unicycle_position_controller",
                    "create_hybrid_unicycle_pose_controller", "create_si_position_controller",
                    "create_si_to_uni_dynamics", "create_si_to_uni_dynamics_with_backwards_motion",
                    "create_si_to_uni_mapping", "create_uni_to_si_dynamics", "np"],
    "transformations": ["create_si_to_uni_dynamics", "create_si_to_uni_dynamics_with_backwards_motion",
                        "create_si_to_uni_mapping", "create_uni_to_si_dynamics", "np"],
    "graph": ["completeGL", "cycle_GL", "delta_disk_neighbors", "lineGL", "np", "randomGL", "random_connectedGL",
              "topological_neighbors"],
    "misc": ["NDArray", "at_pose", "at_position", "calculate_global_distance_points", "determine_font_size",
             "determine_marker_size", "generate_initial_conditions", "np", "plt", "rotation_matrix"],
}


def run_probe(api: str | None, code: str = PROBE) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("TWIN_")}
    env.update(MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    if api is not None:
        env["TWIN_RPS_API"] = api
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("api", ["v2", None, " V2 "])
def test_v2_namespaces(api):
    proc = run_probe(api)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for name, expected in V2_NAMES.items():
        assert out[name]["names"] == expected, name
        assert set(out[name]["module_of"].values()) <= {f"rps._v2.{m}" for m in ("controllers", "transformations",
                                                                                   "graph", "misc")}
    assert out["controllers"]["module_of"]["create_si_to_uni_mapping"] == "rps._v2.transformations"
    assert out["np_is_numpy"] and not out["plt_is_pyplot"]  # V2's misc has no plt


def test_v1_namespaces_and_no_sensors():
    proc = run_probe("v1")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for name, expected in V1_NAMES.items():
        assert out[name]["names"] == expected, name
    assert out["graph"]["module_of"]["cycle_GL"] == "rps._v1.graph"
    assert out["misc"]["module_of"]["generate_initial_conditions"] == "rps._v1.misc"
    assert out["np_is_numpy"] and out["plt_is_pyplot"]  # scripts rely on plt from misc
    message = out["sensors"]["error"]
    assert "V2" in message and "TWIN_RPS_API=v1" in message


def test_v1_sensors_import_error_type():
    proc = run_probe("v1", "import rps.utilities.sensors")
    assert proc.returncode == 1 and "ImportError: rps.utilities.sensors exists only in the V2 API" in proc.stderr


def test_bad_generation_is_refused():
    proc = run_probe("v3", "import rps.utilities.graph")
    assert proc.returncode == 1 and "TWIN_RPS_API must be 'v1' or 'v2', not 'v3'" in proc.stderr


def test_same_results_through_facade():
    code = ("import numpy as np\nfrom rps.utilities.graph import *\nfrom rps.utilities.transformations import *\n"
            "f = create_si_to_uni_dynamics(linear_velocity_gain=2, angular_velocity_limit=1)\n"
            "print(f(np.array([[0.1], [0.1]]), np.zeros((3, 1)))[1, 0])")
    # V2: atan2(0.1, 0.1) / (pi/2) = 0.5; V1 uses the gained speed: atan2(0.1, 0.2) / (pi/2)
    assert float(run_probe("v2", code).stdout) == 0.5
    assert float(run_probe("v1", code).stdout) == pytest.approx(0.2951672353008665, abs=1e-15)
