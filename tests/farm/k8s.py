#!/usr/bin/env python3
"""The Kubernetes recipe of docs/farm.md without a cluster.

    tests/farm/k8s.py PATH/TO/secondlight

1. Parses docs/farm/k8s/*.yaml and checks what a cluster would rely on:
   batch/v1 Jobs with generated names (a second frame must not collide),
   restartPolicy Never, an Indexed tiles Job whose TILES equals its
   completions, THREADS equal to the cpu limit.
2. Runs each container's command locally, as the pods would, with the
   volume's paths replaced by a temporary directory: pass 1, the tiles with
   JOB_COMPLETION_INDEX = 0 … N-1, assemble; `cmp`s the frame with a
   one-process render. Then removes one tile and runs the tiles Job again:
   only that tile is rendered, the frame is the same.
3. Runs docs/farm/k8s/run.sh against a stand-in `kubectl` whose tiles Job
   fails: run.sh must stop at once with an error (not wait out its
   timeout) and never create the assemble Job.
"""

import filecmp
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
K8S = ROOT / "docs" / "farm" / "k8s"
TILES = 3


def fail(why):
    print(f"FAIL farm/k8s: {why}", file=sys.stderr)
    sys.exit(1)


def env_of(container):
    return {e["name"]: str(e["value"]) for e in container.get("env", [])}


def check_manifests():
    jobs = {}
    for name in ["sl-photons", "sl-tiles", "sl-assemble"]:
        path = K8S / f"{name}.yaml"
        job = yaml.safe_load(path.read_text())
        where = f"{path.relative_to(ROOT)}"
        if (job.get("apiVersion"), job.get("kind")) != ("batch/v1", "Job"):
            fail(f"{where}: not a batch/v1 Job")
        meta = job["metadata"]
        if "name" in meta or meta.get("generateName") != f"{name}-":
            fail(f"{where}: needs generateName: {name}- and no fixed name (a second frame would collide)")
        pod = job["spec"]["template"]["spec"]
        if pod.get("restartPolicy") != "Never":
            fail(f"{where}: restartPolicy must be Never (a failed render must fail the pod)")
        (container,) = pod["containers"]
        env = env_of(container)
        if "THREADS" in env and env["THREADS"] != str(container["resources"]["limits"]["cpu"]):
            fail(f"{where}: THREADS {env['THREADS']} differs from the cpu limit")
        jobs[name] = job
    tiles = jobs["sl-tiles"]["spec"]
    if tiles.get("completionMode") != "Indexed":
        fail("sl-tiles.yaml: completionMode must be Indexed (it sets JOB_COMPLETION_INDEX)")
    (tile,) = tiles["template"]["spec"]["containers"]
    (assemble,) = jobs["sl-assemble"]["spec"]["template"]["spec"]["containers"]
    for what, env in [("sl-tiles.yaml", env_of(tile)), ("sl-assemble.yaml", env_of(assemble))]:
        if env["TILES"] != str(tiles["completions"]):
            fail(f"{what}: TILES {env['TILES']} differs from sl-tiles.yaml's completions {tiles['completions']}")
    print(f"manifests: 3 Jobs, generated names, Indexed tiles, TILES = completions = {tiles['completions']}")
    return jobs


def run_pod(job, env, index=None):
    """Runs a Job's container command as its pod would, locally."""
    (container,) = job["spec"]["template"]["spec"]["containers"]
    pod_env = {**os.environ, **env_of(container), **env}
    if index is not None:
        pod_env["JOB_COMPLETION_INDEX"] = str(index)
    argv = container["command"] + container.get("args", [])
    r = subprocess.run(argv, env=pod_env, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        fail(f"{job['metadata']['generateName']} pod {index}: exit {r.returncode}: {r.stderr}")
    return r.stderr


def run_locally(jobs, sl, tmp):
    config = tmp / "config.toml"
    config.write_text(
        f'scene = "{ROOT}/scenes/spotlight-room.gltf"\nseed = 7\n[image]\nwidth = 64\nheight = 48\nspp = 2\n'
        "[photons]\nglobal = 20000\n[gather]\nstratified = 8\nexplicit = 16\n"
    )
    full = tmp / "full.exr"
    subprocess.run(
        [sl, "render", config, "--set", f"output.exr={full}", "--set", f"output.png={tmp / 'full.png'}"],
        check=True,
        capture_output=True,
        timeout=600,
    )
    run = tmp / "runs" / "frame-0001"
    env = {
        "CONFIG": str(config),
        "RUN": str(run),
        "TILES": str(TILES),
        "THREADS": "1",
        "PATH": f"{Path(sl).parent}:{os.environ['PATH']}",
    }
    run_pod(jobs["sl-photons"], env)
    for i in range(TILES):
        run_pod(jobs["sl-tiles"], env, i)
    run_pod(jobs["sl-assemble"], env)
    same(run / "frame.exr", full)
    same(run / "frame.png", tmp / "full.png")

    # Running the tiles Job again renders only the missing tile.
    (run / "frame.tile-1-of-3.exr").unlink()
    before = {i: (run / f"frame.tile-{i}-of-3.exr").stat().st_mtime_ns for i in (0, 2)}
    for i in range(TILES):
        run_pod(jobs["sl-tiles"], env, i)
    after = {i: (run / f"frame.tile-{i}-of-3.exr").stat().st_mtime_ns for i in (0, 2)}
    if before != after:
        fail("running the tiles Job again re-rendered tiles that were done")
    run_pod(jobs["sl-assemble"], env)
    same(run / "frame.exr", full)
    print("re-run of the tiles Job: only tile 1 rendered again; frame identical")


def same(a, b):
    if not filecmp.cmp(a, b, shallow=False):
        fail(f"{a} differs from the one-process render {b}")
    print(f"identical: {a.name} = one-process {b.name} ({a.stat().st_size} bytes)")


FAKE_KUBECTL = """#!/bin/bash
# A stand-in kubectl: Jobs are created at once; sl-photons-* completes,
# sl-tiles-* fails. It logs every call.
echo "$*" >>"$KUBECTL_LOG"
case "$1" in
  set) cat "${@: -4:1}" ;;
  create) name=$(grep -m1 -oE 'generateName: [a-z-]+' | cut -d' ' -f2); echo "job/${name}x1" ;;
  get) case "$2" in job/sl-tiles-*) echo "FailureTarget Failed " ;; *) echo "Complete " ;; esac ;;
esac
"""


def run_script_with_failing_tiles(tmp):
    bindir = tmp / "fakebin"
    bindir.mkdir()
    kubectl = bindir / "kubectl"
    kubectl.write_text(FAKE_KUBECTL)
    kubectl.chmod(0o755)
    log = tmp / "kubectl.log"
    env = dict(os.environ, PATH=f"{bindir}:{os.environ['PATH']}", KUBECTL_LOG=str(log), RUN="/data/runs/f2")
    env["POLL_SECONDS"] = "0.1"
    t = time.monotonic()
    r = subprocess.run([K8S / "run.sh"], env=env, capture_output=True, text=True, timeout=60)
    seconds = time.monotonic() - t
    calls = log.read_text()
    if r.returncode == 0 or "job/sl-tiles-x1 failed" not in r.stderr:
        fail(f"run.sh did not report the failed tiles Job: exit {r.returncode}, {r.stderr}")
    if "sl-assemble" in calls or "RUN=/data/runs/f2" not in calls:
        fail(f"run.sh went on after a failed Job or did not set RUN: {calls}")
    print(f"run.sh with a failing tiles Job: exit {r.returncode} after {seconds:.1f} s, no assemble Job")


def main():
    if len(sys.argv) != 2:
        fail("usage: tests/farm/k8s.py PATH/TO/secondlight")
    sl = os.path.realpath(sys.argv[1])
    start = time.monotonic()
    jobs = check_manifests()
    tmp = Path(tempfile.mkdtemp(prefix="sl-farm-k8s."))
    try:
        run_locally(jobs, sl, tmp)
        run_script_with_failing_tiles(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"PASS farm/k8s in {time.monotonic() - start:.1f} s")


if __name__ == "__main__":
    main()
