"""The browser viewer: its routes over plain HTTP against a real `graingrasp serve`, then the page
itself driven in headless Chromium (selenium), drawing maps and a grasp and showing errors.

``GRAINGRASP_UPDATE_DOCS=1`` also copies the grasp's screenshot to docs/viewer.png.
"""

from __future__ import annotations

import http.client
import io
import json
import os
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from model.hand.asset import load_hand_asset
from model.io.cloud import load_mesh, sample_mesh
from service.api.viewer import EXAMPLES, plotly_js_path
from tests.harness import REPO, ServiceProcess, http_json
from tests.service.test_api import multipart
from tests.system_tools import require

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")
CDN_URL = re.compile(rb"https?://")


@pytest.fixture(scope="module")
def svc(tmp_path_factory):
    with ServiceProcess(tmp_path_factory.mktemp("viewer"), grpc=False) as s:
        yield s


def raw_get(svc: ServiceProcess, path: str) -> http.client.HTTPResponse:
    """One GET that does not follow redirects (urllib would)."""
    conn = http.client.HTTPConnection("127.0.0.1", svc.port, timeout=30)
    conn.request("GET", path)
    return conn.getresponse()


# --- plain HTTP ---
def test_root_redirects_to_a_page_that_loads_only_its_own_scripts(svc):
    r = raw_get(svc, "/")
    assert r.status == 307 and r.getheader("Location") == "/viewer"
    st, h, html = http_json("GET", svc.url("/viewer"))
    assert st == 200 and h["Content-Type"].startswith("text/html")
    assert b'src="/viewer/plotly.min.js"' in html and b'src="/viewer/viewer.js"' in html
    assert not CDN_URL.search(html)
    st, h, js = http_json("GET", svc.url("/viewer/viewer.js"))
    assert st == 200 and "javascript" in h["Content-Type"] and b"/contact_maps" in js
    assert not CDN_URL.search(js)
    for el in (
        b"file",
        b"example",
        b"units",
        b"maps-btn",
        b"grasp-btn",
        b"cancel-btn",
        b"state",
        b"progress",
        b"error",
        b"iterations",
        b"download-json",
        b"download-obj",
        b"plot",
    ):
        assert b'id="' + el + b'"' in html
    # The page is not in the API schema; the examples and /viewer/cloud are.
    paths = http_json("GET", svc.url("/openapi.json"))[2]["paths"]
    assert "/viewer" not in paths and "/viewer/cloud" in paths and "/viewer/examples/{name}" in paths


def test_plotly_js_is_the_wheels_file_with_a_long_cache(svc):
    st, h, body = http_json("GET", svc.url("/viewer/plotly.min.js"))
    assert st == 200 and "javascript" in h["Content-Type"]
    assert body == plotly_js_path().read_bytes()
    assert "max-age=31536000" in h["Cache-Control"]


def test_every_example_is_held_out_from_training():
    from model.objects.split import object_ids

    held_out = set(object_ids("test"))
    assert [name for name, (oid, _) in EXAMPLES.items() if oid not in held_out] == []


def test_examples_are_deterministic_upright_clouds_in_metres(svc):
    st, _, listing = http_json("GET", svc.url("/viewer/examples"))
    assert st == 200 and [e["name"] for e in listing] == list(EXAMPLES)
    assert all(e["description"] and e["object_id"] for e in listing)
    for e in listing:
        st, _, ex = http_json("GET", svc.url(f"/viewer/examples/{e['name']}"))
        pts = np.array(ex["points"])
        assert st == 200 and ex["units"] == "m" and pts.shape == (3000, 3) and np.isfinite(pts).all()
        ext = np.ptp(pts, axis=0)
        assert 0.03 < ext.max() < 0.25, (e["name"], ext)  # hand-sized, in metres
        assert http_json("GET", svc.url(f"/viewer/examples/{e['name']}"))[2]["points"] == ex["points"]
    st, h, raw = http_json("GET", svc.url("/viewer/examples/box?format=npy"))
    assert st == 200 and h["Content-Type"] == "application/octet-stream"
    box = http_json("GET", svc.url("/viewer/examples/box"))[2]["points"]
    assert np.array_equal(np.load(io.BytesIO(raw), allow_pickle=False), np.array(box))


def test_unknown_example_is_a_404_problem(svc):
    st, h, p = http_json("GET", svc.url("/viewer/examples/teapot"))
    assert st == 404 and h["Content-Type"] == "application/problem+json"
    assert "teapot" in p["detail"] and "box" in p["detail"]


def test_cloud_of_an_upload_is_the_services_sampling_in_the_files_units(svc, box_stl):
    body, headers = multipart({"units": "mm", "seed": "5"}, {"file": ("box.stl", box_stl)})
    st, _, c = http_json("POST", svc.url("/viewer/cloud"), body, headers)
    assert st == 200 and c["units"] == "mm" and c["seed"] == 5
    pts = np.array(c["points"])
    assert pts.shape == (3000, 3)
    assert np.allclose(np.ptp(pts, axis=0), (60, 50, 80), atol=2)  # millimetres, as the file
    assert np.array_equal(pts, sample_mesh(load_mesh(box_stl, ".stl"), 3000, 5))
    # The same seed gives /contact_maps the same cloud whether it gets the file or these points.
    st, _, by_file = http_json("POST", svc.url("/contact_maps"), body, headers)
    st2, _, by_points = http_json("POST", svc.url("/contact_maps"), {"points": c["points"], "units": "mm", "seed": 5})
    assert st == st2 == 200 and by_file["labels"] == by_points["labels"]


def test_cloud_refuses_what_the_upload_endpoints_refuse(svc):
    body, headers = multipart({}, {"file": ("box.txt", b"1 2 3")})
    st, _, p = http_json("POST", svc.url("/viewer/cloud"), body, headers)
    assert st == 422 and p["field"] == "file" and ".npy" in p["detail"]
    body, headers = multipart({"units": "feet"}, {"file": ("box.stl", b"x" * 200)})
    st, _, p = http_json("POST", svc.url("/viewer/cloud"), body, headers)
    assert st == 422 and p["field"] == "units"
    st, _, p = http_json("POST", svc.url("/viewer/cloud"), {"points": [[0, 0, 0]]})
    assert st == 422 and p["field"] == "file"


# --- the page in a browser ---
@pytest.fixture(scope="module")
def browser():
    require(str(CHROMIUM), str(CHROMEDRIVER), package="chromium chromium-driver")
    webdriver = pytest.importorskip("selenium.webdriver")
    opts = webdriver.ChromeOptions()
    opts.binary_location = str(CHROMIUM)
    # SwiftShader: WebGL without a GPU, which plotly's 3D traces need.
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--window-size=1400,900",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--hide-scrollbars",
    ):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=opts, service=webdriver.ChromeService(executable_path=str(CHROMEDRIVER)))
    # The page's own size, not the window's (which includes the browser's frame), for the screenshot.
    driver.execute_cdp_cmd(
        "Emulation.setDeviceMetricsOverride", {"width": 1400, "height": 900, "deviceScaleFactor": 1, "mobile": False}
    )
    driver.set_script_timeout(30)
    yield driver
    driver.quit()


def wait_for(driver, predicate, timeout: float = 30, what: str = "the page"):
    """predicate(driver)'s first truthy value, polled; fails with the page's error box if it never comes."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = predicate(driver)
        if value:
            return value
        time.sleep(0.1)
    err = driver.find_element("id", "error").text
    state = driver.find_element("id", "state").text
    pytest.fail(f"timed out waiting for {what} (state {state!r}, error {err!r})")


PLOT_TRACES = """return (document.getElementById('plot').data || []).map(t => ({
  type: t.type, name: t.name, n: t.x ? t.x.length : 0, faces: t.i ? t.i.length : 0,
  color: t.marker ? t.marker.color : t.color}));"""


def traces(driver) -> list[dict]:
    return driver.execute_script(PLOT_TRACES)


def open_page(driver, svc):
    driver.get(svc.url("/viewer"))
    wait_for(
        driver,
        lambda d: len(d.find_elements("css selector", "#example option")) > len(EXAMPLES),
        what="the example list",
    )


def choose_example(driver, name: str):
    from selenium.webdriver.support.ui import Select

    Select(driver.find_element("id", "example")).select_by_value(name)
    wait_for(
        driver, lambda d: [t for t in traces(d) if t["type"] == "scatter3d" and t["n"] == 3000], what="the grey cloud"
    )


def set_number(driver, el_id: str, value):
    el = driver.find_element("id", el_id)
    el.clear()
    el.send_keys(str(value))


def test_page_draws_contact_maps_and_a_grasp(svc, browser, tmp_path):
    d = browser
    open_page(d, svc)
    choose_example(d, "cylinder")
    assert d.find_element("id", "units").get_attribute("value") == "m"
    assert d.find_element("id", "grasp-btn").is_enabled() and not d.find_element("id", "download-obj").is_enabled()

    d.find_element("id", "maps-btn").click()
    coloured = wait_for(
        d,
        lambda d: [t for t in traces(d) if t["type"] == "scatter3d" and not t["name"].startswith(("object", "none"))],
        what="the contact map",
    )
    pts = [t for t in traces(d) if t["type"] == "scatter3d"]
    assert sum(t["n"] for t in pts) == 3000 and {t["color"] for t in coloured} <= {
        "#e41a1c",
        "#1fa82a",
        "#1f4fe0",
        "#f2c500",
        "#e01fd0",
    }

    # 40 x 2 proves the page; the docs picture is worth the service's defaults, a grasp that holds.
    docs = os.environ.get("GRAINGRASP_UPDATE_DOCS") == "1"
    set_number(d, "iterations", 300 if docs else 40)
    set_number(d, "directions", 6 if docs else 2)
    set_number(d, "seed", 1)  # a map that all five fingers touch
    # A slider's value reaches the request: the result echoes the weights it used.
    d.execute_script(
        "const e = document.getElementById('w-pinky'); e.value = '0.5';e.dispatchEvent(new Event('input'));"
    )
    assert d.find_element("id", "w-pinky-value").text == "0.5"
    d.find_element("id", "grasp-btn").click()
    wait_for(d, lambda d: d.find_element("id", "state").text == "succeeded", timeout=120, what="the grasp")
    wait_for(d, lambda d: any(t["type"] == "mesh3d" for t in traces(d)), what="the hand")

    job_id = d.find_element("id", "job-id").text
    st, _, job = http_json("GET", svc.url(f"/jobs/{job_id}"))
    assert st == 200 and job["result"]["finger_weights"]["pinky"] == 0.5
    hand = load_hand_asset("builtin")
    mesh = next(t for t in traces(d) if t["type"] == "mesh3d")
    assert mesh["n"] == hand.num_vertices == len(job["result"]["vertices"]) and mesh["faces"] == len(hand.faces)
    # The cloud is coloured by the map the grasp used, finger by finger.
    labels = np.array(job["result"]["contact_map"]["labels"])
    fingers = ["none", "thumb", "index", "middle", "ring", "pinky"]
    drawn = {t["name"].split(" ")[0]: t["n"] for t in traces(d) if t["type"] == "scatter3d"}
    assert drawn == {fingers[k]: int(n) for k, n in zip(*np.unique(labels, return_counts=True), strict=True)}
    assert d.find_element("id", "progress").get_attribute("value") == "1"
    assert d.find_element("id", "download-json").is_enabled() and d.find_element("id", "download-obj").is_enabled()
    notes = d.find_element("id", "notes").text
    assert "chosen:" in notes and all(n in notes for n in job["result"]["notes"])

    # No script error, no failed load (the console's SEVERE level holds both).
    assert not [e for e in d.get_log("browser") if e["level"] == "SEVERE"]
    shot = tmp_path / "viewer.png"
    time.sleep(0.5)  # WebGL's last frame
    d.save_screenshot(str(shot))
    assert shot.stat().st_size > 20_000
    if docs:
        shutil.copyfile(shot, REPO / "docs" / "viewer.png")


def test_page_cancels_a_running_grasp(svc, browser):
    d = browser
    open_page(d, svc)
    choose_example(d, "box")
    set_number(d, "iterations", 5000)
    d.find_element("id", "grasp-btn").click()
    wait_for(d, lambda d: d.find_element("id", "state").text == "running", timeout=60, what="the job to start")
    wait_for(d, lambda d: d.find_element("id", "cancel-btn").is_enabled(), what="the cancel button")
    d.find_element("id", "cancel-btn").click()
    wait_for(d, lambda d: d.find_element("id", "state").text == "cancelled", timeout=60, what="the cancel")
    assert d.find_element("id", "error").text == "" and not d.find_element("id", "download-obj").is_enabled()
    assert not any(t["type"] == "mesh3d" for t in traces(d))


def test_page_shows_the_servers_detail_for_a_bad_upload(svc, browser, tmp_path):
    broken = tmp_path / "broken.stl"
    broken.write_bytes(b"solid broken\n  facet normal 0 0 1\n    outer loop\n      vertex 1 2\n")
    body, headers = multipart({"units": "mm", "seed": "0"}, {"file": ("broken.stl", broken.read_bytes())})
    st, _, problem = http_json("POST", svc.url("/viewer/cloud"), body, headers)
    assert st == 422
    d = browser
    open_page(d, svc)
    d.find_element("id", "units").send_keys("mm")
    d.find_element("id", "file").send_keys(str(broken))
    text = wait_for(d, lambda d: d.find_element("id", "error").text, what="the error message")
    assert text == problem["detail"]
    assert not d.find_element("id", "maps-btn").is_enabled()


def test_a_partial_example_and_a_depth_image_come_with_their_camera_and_table(svc):
    st, _, whole = http_json("GET", svc.url("/viewer/examples/box"))
    st2, _, part = http_json("GET", svc.url("/viewer/examples/box?view=partial"))
    assert st == st2 == 200 and "camera" not in whole and len(part["points"]) == 3000
    cam, pts = np.array(part["camera"]), np.array(part["points"])
    # Every point faces the camera: nearer to it than the box's centre is, give or take the box.
    assert (np.linalg.norm(pts - cam, axis=1) < np.linalg.norm(np.array(whole["points"]).mean(0) - cam) + 0.03).all()
    from tests.model.io.test_depth import K, render
    from tests.service.test_api import _png16, multipart

    body, headers = multipart(
        {"intrinsics": json.dumps({"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy})},
        {"depth": ("scene.png", _png16(render([-0.03, 0.03, 0.7], [0.03, 0.1, 0.76])))},
    )
    st, _, c = http_json("POST", svc.url("/viewer/cloud"), body, headers)
    assert st == 200 and c["camera"] == [0.0, 0.0, 0.0] and c["units"] == "m"
    assert np.allclose(c["support_plane"]["normal"], [0, -1, 0], atol=0.01) and len(c["points"]) > 500
    body, headers = multipart({}, {"depth": ("scene.png", b"not a png")})
    st, _, p = http_json("POST", svc.url("/viewer/cloud"), body, headers)
    assert st == 422 and p["field"] == "intrinsics"


def test_page_draws_a_partial_view_with_its_camera_and_grasps_it(svc, browser):
    d = browser
    d.get_log("browser")  # what earlier tests left in the log (a refused upload is one) is theirs
    open_page(d, svc)
    d.find_element("id", "partial").click()
    choose_example(d, "cylinder")
    wait_for(d, lambda d: any(t["name"] == "camera" for t in traces(d)), what="the camera marker")
    assert "seen by one camera" in d.find_element("id", "object-info").text
    set_number(d, "iterations", 30)
    set_number(d, "directions", 2)
    d.find_element("id", "grasp-btn").click()
    wait_for(d, lambda d: d.find_element("id", "state").text == "succeeded", timeout=120, what="the grasp")
    job_id = d.find_element("id", "job-id").text
    st, _, job = http_json("GET", svc.url(f"/jobs/{job_id}"))
    assert st == 200 and any("unseen back" in n for n in job["result"]["notes"])  # the camera reached the job
    assert not [e for e in d.get_log("browser") if e["level"] == "SEVERE"]


def test_page_sends_regions_and_the_hand_and_steps_through_the_grasps(svc, browser):
    from selenium.webdriver.support.ui import Select

    d = browser
    d.get_log("browser")
    open_page(d, svc)
    choose_example(d, "cylinder")
    d.find_element("id", "regions-box").click()
    d.find_element("id", "contact-on").click()  # the top of the object, a box half its size
    wait_for(d, lambda d: any(t["name"] == "contact region" for t in traces(d)), what="the contact region")
    Select(d.find_element("id", "hand")).select_by_value("left")
    set_number(d, "n-grasps", 2)
    set_number(d, "iterations", 30)
    set_number(d, "directions", 2)
    d.find_element("id", "grasp-btn").click()
    wait_for(d, lambda d: d.find_element("id", "state").text == "succeeded", timeout=120, what="the grasp")
    st, _, job = http_json("GET", svc.url(f"/jobs/{d.find_element('id', 'job-id').text}"))
    r = job["result"]
    assert st == 200 and r["hand_model"]["side"] == "left"
    labels = np.array(r["contact_map"]["labels"])
    assert labels.max() > 0 and (labels > 0).sum() < len(labels) / 2  # the region held the contacts
    assert len(r["grasps"]) == 2  # two maps, two directions each: two hands 2 cm apart among four
    first_x = "return document.getElementById('plot').data.find(t => t.name === 'hand').x[0]"
    first = d.execute_script(first_x)
    assert first == pytest.approx(r["grasps"][0]["vertices"][0][0])
    d.find_element("id", "next-grasp").click()
    wait_for(d, lambda d: "grasp 2 of 2" in d.find_element("id", "grasp-index").text, what="the second grasp")
    assert d.execute_script(first_x) == pytest.approx(r["grasps"][1]["vertices"][0][0])
    assert not [e for e in d.get_log("browser") if e["level"] == "SEVERE"]
