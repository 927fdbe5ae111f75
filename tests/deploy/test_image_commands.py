"""The container image's own commands, proven without a Docker engine (there is none here).

The Dockerfile is linted with hadolint and the compose file validated with docker-compose when it
is installed. Then the package is installed into a plain virtualenv exactly as the image's build
stage does (`pip install torch==2.13.0`, then `pip install .`, not editable), and the commands the
image and the compose services run (their CMD, command and health checks), with the environment
they set, serve a real job against a real Redis.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from model.weights import shipped_weights
from service.settings import Settings
from tests.harness import REPO, RedisServer, free_port, http_json
from tests.system_tools import require

DOCKERFILE = (REPO / "Dockerfile").read_text()
COMPOSE = yaml.safe_load((REPO / "docker-compose.yml").read_text())
#: Variables the compose file or .env use that are not service settings.
COMPOSE_ONLY = {
    "GRAINGRASP_VERSION",
    "GRAINGRASP_HTTP_PUBLISH",
    "GRAINGRASP_GRPC_PUBLISH",
    "GRAINGRASP_FLOWER_PUBLISH",
    "GRAINGRASP_WORKER_CONCURRENCY",
}


def _instruction(name: str) -> str:
    (line,) = [x for x in DOCKERFILE.splitlines() if x.startswith(name + " ")]
    return line[len(name) + 1 :]


def _image_env() -> dict[str, str]:
    """The final stage's ENV (the build stage's ENV lines come before the second FROM)."""
    final = DOCKERFILE.split("\nFROM ${PYTHON_IMAGE}\n", 1)[1]
    body = re.search(r"^ENV (.*?)(?<!\\)\n", final, re.S | re.M).group(1)
    pairs = re.findall(r"(\w+)=(\S+)", body.replace("\\\n", " "))
    return dict(pairs)


def test_dockerfile_lints_clean_and_is_what_the_issue_asks():
    hadolint = shutil.which("hadolint") or str(Path(sys.executable).parent / "hadolint")
    r = subprocess.run([hadolint, str(REPO / "Dockerfile")], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert DOCKERFILE.count("\nFROM ") + DOCKERFILE.startswith("FROM ") == 2  # multi-stage
    assert re.search(r"^USER 10001:10001$", DOCKERFILE, re.M)  # not root
    assert "download.pytorch.org/whl/cpu" in DOCKERFILE  # the CPU torch wheel
    assert json.loads(_instruction("CMD")) == ["graingrasp", "serve"]
    assert "HEALTHCHECK" in DOCKERFILE


def test_compose_file_names_real_settings_and_commands():
    services = COMPOSE["services"]
    assert set(services) == {"redis", "api", "worker", "flower"}
    assert services["flower"]["profiles"] == ["flower"]
    assert "--appendonly" in services["redis"]["command"]  # persistence
    known = {f"GRAINGRASP_{n.upper()}" for n in Settings.model_fields} | COMPOSE_ONLY
    env_example = dict(
        line.split("=", 1)
        for line in (REPO / ".env.example").read_text().splitlines()
        if line and not line.startswith("#")
    )
    used = set(env_example) | {k for s in services.values() for k in (s.get("environment") or {})}
    used = {k for k in used if k.startswith("GRAINGRASP_")}
    assert used <= known, f"not settings: {sorted(used - known)}"
    assert services["api"]["command"][:2] == ["graingrasp", "serve"]
    assert services["worker"]["command"] == ["graingrasp", "worker"]


def test_docker_compose_config_validates(tmp_path):
    require("docker-compose", package="docker-compose")
    shutil.copy(REPO / ".env.example", tmp_path / ".env")
    shutil.copy(REPO / "docker-compose.yml", tmp_path / "docker-compose.yml")
    r = subprocess.run(["docker-compose", "config", "--quiet"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="module")
def plain_venv(tmp_path_factory) -> Path:
    """A fresh virtualenv with the package installed as the image's build stage installs it."""
    venv = tmp_path_factory.mktemp("image") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", "--disable-pip-version-check"]
    subprocess.run(pip + ["torch==2.13.0"], check=True, timeout=900)
    subprocess.run(pip + [str(REPO)], check=True, timeout=900)
    return venv


def _run_image_command(venv: Path, argv: list[str], env: dict, log: Path) -> subprocess.Popen:
    exe = [str(venv / "bin" / argv[0]), *argv[1:]]
    # Not from the repository: the installed package (weights, hand, proto) must be complete.
    return subprocess.Popen(
        exe, cwd=log.parent, env=env, stdout=open(log, "wb"), stderr=subprocess.STDOUT, start_new_session=True
    )


def _until_healthy(venv: Path, argv: list[str], env: dict, proc: subprocess.Popen, log: Path, timeout=120):
    exe = [str(venv / "bin" / argv[0]), *argv[1:]]
    deadline = time.time() + timeout
    while time.time() < deadline:
        assert proc.poll() is None, log.read_text()
        if subprocess.run(exe, env=env, capture_output=True).returncode == 0:
            return
        time.sleep(1)
    pytest.fail(f"{' '.join(argv)} never passed:\n{log.read_text()}")


def _stop(*procs):
    import signal

    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(45)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)


def _env(tmp: Path, **extra) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("GRAINGRASP_")}
    env.update(_image_env())
    env.update(
        GRAINGRASP_JOB_STORE=str(tmp / "jobs.sqlite3"),
        GRAINGRASP_PORT=str(free_port()),
        GRAINGRASP_GRPC_PORT=str(free_port()),
        GRAINGRASP_WORKERS="1",
        GRAINGRASP_THREADS_PER_WORKER="1",
        MPLCONFIGDIR=str(tmp / "mpl"),
        **extra,
    )
    return env


def _grasp(port: str, cloud) -> dict:
    st, _, j = http_json(
        "POST", f"http://127.0.0.1:{port}/grasp?wait=120", {"points": cloud.tolist(), "iterations": 20, "directions": 2}
    )
    assert st == 200, j
    return j


def test_installed_package_is_complete(plain_venv):
    py = str(plain_venv / "bin" / "python")
    code = (
        "import model.weights as w, service.grpc.graingrasp_pb2 as pb, model.hand.asset as a;"
        "print(w.shipped_weights('cvae').stat().st_size, a.load_hand_asset('builtin').num_vertices)"
    )
    out = subprocess.run([py, "-c", code], capture_output=True, text=True, cwd="/", check=True).stdout.split()
    assert int(out[0]) == shipped_weights("cvae").stat().st_size and int(out[1]) > 700


def test_image_cmd_and_healthcheck_serve_a_job(plain_venv, tmp_path, box_cloud):
    env = _env(tmp_path)
    cmd = json.loads(_instruction("CMD"))
    health = json.loads(re.search(r"CMD (\[.*\])", _instruction("HEALTHCHECK")).group(1))
    api = _run_image_command(plain_venv, cmd, env, tmp_path / "api.log")
    try:
        _until_healthy(plain_venv, health, env, api, tmp_path / "api.log")
        assert _grasp(env["GRAINGRASP_PORT"], box_cloud)["state"] == "succeeded"
    finally:
        _stop(api)
    assert api.returncode == 0


def test_compose_api_and_worker_commands_serve_a_job(plain_venv, tmp_path, box_cloud):
    redis = RedisServer(tmp_path).start()
    services = COMPOSE["services"]
    env = _env(tmp_path, GRAINGRASP_BROKER_URL=redis.url)
    try:
        worker = _run_image_command(plain_venv, services["worker"]["command"], env, tmp_path / "worker.log")
        api = _run_image_command(plain_venv, services["api"]["command"], env, tmp_path / "api.log")
        try:
            for svc, proc, log in (("worker", worker, "worker.log"), ("api", api, "api.log")):
                test = services[svc]["healthcheck"]["test"]
                assert test[0] == "CMD"
                _until_healthy(plain_venv, test[1:], env, proc, tmp_path / log)
            job = _grasp(env["GRAINGRASP_PORT"], box_cloud)
            assert job["state"] == "succeeded" and job["result"]["hand_model"]["name"] == "builtin"
        finally:
            _stop(api, worker)
    finally:
        redis.stop()
