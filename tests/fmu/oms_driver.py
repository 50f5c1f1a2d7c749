"""One FMU run in OpenModelica's OMSimulator through its own Python package (`OMSimulator.Capi`,
ctypes over libOMSimulator), in a process of its own: `python oms_driver.py JOB.json`.

JOB: {"fmu", "temp", "kind" ("cs": a weakly coupled system, OMSimulator's master; "me": a
strongly coupled one, its CVode), "dt", "steps", "tolerance", "reals", "integers",
"booleans" (start values by FMI name), "outputs" (FMI names to read)}. The start values are
set between instantiate and initialize, as OMSimulator's own scripts do; after initialize and
after each `stepUntil(n dt)` every output is read with `getReal` (the value OMSimulator's master
sees). Prints one JSON line: {"version", "rows": [[y at t = 0], [y at dt], ...], "status":
the first non-ok call or null}."""
from __future__ import annotations

import json
import sys


def main(job_path: str) -> int:
    job = json.loads(open(job_path).read())
    from OMSimulator import Capi as oms  # OMSimulator's installed lib/ folder on PYTHONPATH

    failed: list[str] = []

    def ok(what: str, status) -> None:
        code = getattr(status, "value", status)  # OMSimulator.capi.Status, an Enum
        if code != 0 and not failed:
            failed.append(f"{what}: {status}")

    model, root = "m", "m.root"
    fmu = root + ".quad"
    oms.setTempDirectory(job["temp"])
    ok("newModel", oms.newModel(model))
    ok("addSystem", oms.addSystem(root, 1 if job["kind"] == "cs" else 2))  # wc / sc
    ok("addSubModel", oms.addSubModel(fmu, job["fmu"]))
    dt, steps = float(job["dt"]), int(job["steps"])
    ok("setStopTime", oms.setStopTime(model, steps * dt))
    if job["kind"] == "cs":
        ok("setFixedStepSize", oms.setFixedStepSize(root, dt))
    else:
        ok("setSolver", oms.setSolver(root, 3))  # oms_solver_sc_cvode
        ok("setTolerance", oms.setTolerance(root, float(job["tolerance"])))
        ok("setVariableStepSize", oms.setVariableStepSize(root, 1e-6, 1e-12, dt))
    ok("instantiate", oms.instantiate(model))
    for name, v in job["reals"].items():
        ok(f"setReal {name}", oms.setReal(f"{fmu}.{name}", float(v)))
    for name, v in job["integers"].items():
        ok(f"setInteger {name}", oms.setInteger(f"{fmu}.{name}", int(v)))
    for name, v in job["booleans"].items():
        ok(f"setBoolean {name}", oms.setBoolean(f"{fmu}.{name}", bool(v)))
    ok("initialize", oms.initialize(model))

    def read() -> list[float]:
        row = []
        for name in job["outputs"]:
            value, status = oms.getReal(f"{fmu}.{name}")
            ok(f"getReal {name}", status)
            row.append(float(value))
        return row

    rows = [read()]
    for n in range(1, steps + 1):
        ok(f"stepUntil {n * dt}", oms.stepUntil(model, n * dt))
        rows.append(read())
    ok("terminate", oms.terminate(model))
    oms.delete(model)
    print(json.dumps({"version": oms.getVersion(), "rows": rows,
                      "status": failed[0] if failed else None}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
