"""What a URDF's size costs Pinocchio, and what the safe reading adds: the basis of the limits.

For chains of n moving joints, each measured in a fresh process (peak memory is per process):
the time of ``pin.buildModelFromUrdf`` and of ``model.createData()`` and the peak resident
memory, which grows with n³ (the defaults of :mod:`elastic_pin.urdf_source` refuse more than
200 moving joints). Then the cost of ``ep.load_arm`` (size checks, mesh resolution, then
Pinocchio on the checked text) as a ratio to the bare ``pin.buildModelFromUrdf`` of the same
file, for the bundled and example-robot-data arms.

Run: ``python benchmarks/bench_urdf_size.py [--quick] [--json PATH]``.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

import pinocchio as pin
from _timing import meta, parse_args, write_json

import elastic_pin as ep

_CHILD = textwrap.dedent(
    """
    import json, resource, sys, time
    import pinocchio as pin
    t0 = time.perf_counter()
    model = pin.buildModelFromUrdf(sys.argv[1])
    t1 = time.perf_counter()
    data = model.createData()
    t2 = time.perf_counter()
    print(json.dumps({"nv": model.nv, "parse_s": t1 - t0, "create_data_s": t2 - t1,
                      "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
    """
)


def chain_urdf(n: int) -> str:
    parts = ['<robot name="chain">', '<link name="l0"/>']
    for i in range(1, n + 1):
        parts.append(
            f'<link name="l{i}"><inertial><mass value="1"/><origin xyz="0 0 0.05"/>'
            '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>'
            "</link>"
        )
        parts.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/>'
            f'<child link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        )
    parts.append("</robot>")
    return "\n".join(parts)


def chain_costs(sizes: list[int], folder: Path) -> list[dict[str, Any]]:
    rows = []
    for n in sizes:
        path = folder / f"chain{n}.urdf"
        path.write_text(chain_urdf(n))
        out = subprocess.run(
            [sys.executable, "-c", _CHILD, str(path)],
            capture_output=True,
            text=True,
            check=True,
            timeout=600,
        ).stdout
        rows.append(json.loads(out))
    return rows


def load_ratio(name: str, repeats: int) -> dict[str, Any]:
    arm = ep.load_arm(name)  # warms the mesh cache, as every later load in a process
    assert arm.urdf_path is not None
    path = str(arm.urdf_path)
    ours, bare = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ep.load_arm(name)
        t1 = time.perf_counter()
        pin.buildModelFromUrdf(path)
        t2 = time.perf_counter()
        ours.append(t1 - t0)
        bare.append(t2 - t1)
    ratios = [a / b for a, b in zip(ours, bare, strict=True)]
    return {
        "arm": name,
        "load_arm_ms": 1e3 * statistics.median(ours),
        "bare_parse_ms": 1e3 * statistics.median(bare),
        "ratio": statistics.median(ratios),
    }


DEFAULT_JSON = Path(__file__).resolve().parent / "results" / "urdf_size.json"


def main(argv: list[str] | None = None) -> None:
    args = parse_args(__doc__ or "", DEFAULT_JSON, argv)
    sizes = [25, 50, 100] if args.quick else [25, 50, 100, 150, 200, 250, 300]
    with tempfile.TemporaryDirectory() as folder:
        chains = chain_costs(sizes, Path(folder))
    print("moving joints | parse [ms] | createData [ms] | peak memory [MB]")
    for row in chains:
        print(
            f"{row['nv']:13d} | {1e3 * row['parse_s']:10.1f} | "
            f"{1e3 * row['create_data_s']:15.1f} | {row['peak_rss_mb']:16.0f}"
        )
    repeats = 5 if args.quick else 21
    loads = [load_ratio(name, repeats) for name in ("two_link", "dexter", "ur5", "panda")]
    print("\narm       | load_arm [ms] | bare parse [ms] | ratio")
    for row in loads:
        print(
            f"{row['arm']:<9} | {row['load_arm_ms']:13.2f} | {row['bare_parse_ms']:15.2f} | "
            f"{row['ratio']:5.1f}"
        )
    write_json(args.json, {"meta": meta(args.quick), "chains": chains, "load_arm": loads})


if __name__ == "__main__":
    main()
