"""The Python module against the command line: same images bit for bit, the documented
exceptions, concurrent renders, interrupts, image I/O, checkpoints and shards."""

import _thread
import os
import pathlib
import subprocess
import threading

import numpy as np
import pytest

import caustica

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = os.environ.get("CAUSTICA_BIN", str(ROOT / "target" / "release" / "caustica"))

SCENE = """
LookAt 0 2 5  0 0.5 0  0 1 0
Camera "perspective" "float fov" [ 45 ]
Film "image" "integer xresolution" [ 40 ] "integer yresolution" [ 32 ]
Integrator "sppm" "integer numiterations" [ 6 ] "integer photonsperiteration" [ 20000 ]
    "float radius" [ 0.15 ]
WorldBegin
LightSource "point" "point from" [ 1 3 1 ] "rgb I" [ 10 10 10 ]
LightSource "spot" "point from" [ -2 3 2 ] "point to" [ 0 0 0 ] "rgb I" [ 20 20 20 ]
Material "matte" "rgb Kd" [ 0.6 0.6 0.6 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -5 0 -5  -5 0 5  5 0 5  5 0 -5 ]
Material "plastic" "rgb Kd" [ 0.2 0.3 0.6 ] "float roughness" 0.05
Shape "sphere" "float radius" [ 0.6 ]
WorldEnd
"""


@pytest.fixture
def scene(tmp_path):
    p = tmp_path / "scene.pbrt"
    p.write_text(SCENE)
    return p


def cli(*args):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return r


def test_a_render_equals_the_cli_image(scene, tmp_path):
    for integrator, extra in [("sppm", ["--iterations", "4", "--photons", "15000"]),
                              ("path", ["--spp", "4"])]:
        out = tmp_path / f"{integrator}.exr"
        cli(scene, "--quiet", "--integrator", integrator, *extra, "--outfile", out)
        kwargs = dict(iterations=4, photons=15000) if integrator == "sppm" else dict(spp=4)
        img = caustica.render(str(scene), integrator=integrator, **kwargs)
        assert img.dtype == np.float32 and img.shape == (32, 40, 3)
        assert np.array_equal(img, caustica.read(out)), integrator
    # Settings given to load apply to its renders.
    loaded = caustica.load(scene, iterations=4, photons=15000)
    assert np.array_equal(caustica.render(loaded), caustica.read(tmp_path / "sppm.exr"))


def test_stats_and_info(scene):
    img, stats = caustica.render(scene, iterations=2, stats=True)
    assert stats["iterations_completed"] == 2
    assert stats["photons_traced"] == 2 * 20000
    assert len(stats["lights"]) == 2
    info = caustica.load(scene).info()
    assert info["resolution"] == (40, 32)
    assert info["lights"] == 2
    assert "sphere" in info["description"]


def test_errors_are_the_documented_exceptions(tmp_path):
    bad = tmp_path / "bad.pbrt"
    bad.write_text('WorldBegin\nShape "sphere" "float radius" [ 1 2 ]\nWorldEnd\n')
    with pytest.raises(caustica.SceneError) as e:
        caustica.load(bad)
    assert e.value.file == str(bad)
    assert (e.value.line, e.value.column) == (2, 16)
    assert "float radius" in e.value.message
    with pytest.raises(caustica.SceneError):
        caustica.render(str(tmp_path / "missing.pbrt"))
    dark = tmp_path / "dark.pbrt"
    dark.write_text('WorldBegin\nShape "sphere"\nWorldEnd\n')
    with pytest.raises(caustica.RenderError, match="no lights"):
        caustica.render(dark)
    with pytest.raises(ValueError):
        caustica.render(None, integrator="bdpt")
    with pytest.raises(ValueError):
        caustica.render(None, radius=-1.0)
    with pytest.raises(TypeError):
        caustica.load(None, iterationz=3)


def test_two_threads_render_at_once(scene):
    want = caustica.render(scene, iterations=3)
    results = [None, None]

    def work(i):
        results[i] = caustica.render(scene, iterations=3, nthreads=1 + i)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(r, want) for r in results)


def test_a_progress_callback_that_raises_stops_the_render(scene):
    calls = []

    def progress(done, total, photons, seconds):
        calls.append((done, total))
        if done == 2:
            raise RuntimeError("enough")

    with pytest.raises(RuntimeError, match="enough"):
        caustica.render(scene, iterations=50, progress=progress)
    assert calls == [(1, 50), (2, 50)]


def test_keyboard_interrupt_stops_after_the_iteration(scene):
    seen = []

    def progress(done, total, photons, seconds):
        seen.append(done)
        if done == 1:
            _thread.interrupt_main()  # as Ctrl-C would

    with pytest.raises(KeyboardInterrupt):
        caustica.render(scene, iterations=200, photons=20000, progress=progress)
    assert len(seen) <= 2


def test_images_read_write_and_diff(tmp_path):
    rng = np.random.default_rng(1)
    img = rng.random((5, 7, 3), dtype=np.float32)
    for ext in ["exr", "pfm"]:
        p = tmp_path / f"a.{ext}"
        caustica.write(p, img)
        assert np.array_equal(caustica.read(p), img)
    d = caustica.diff(img, img)
    assert d["rmse"] == [0.0, 0.0, 0.0] and d["pixels"] == 35
    d = caustica.diff(img * 2, img)
    assert all(r > 0 for r in d["rel_mse"])
    with pytest.raises(ValueError):
        caustica.write(tmp_path / "x.exr", np.zeros((4, 4)))


def test_checkpoints_resume_and_shards(scene, tmp_path):
    straight = caustica.render(scene)
    ck = tmp_path / "state.exr"
    first = caustica.render(scene, iterations=3, checkpoint=ck)
    assert first.shape == straight.shape and ck.exists()
    resumed = caustica.resume(ck, iterations=6)
    assert np.array_equal(resumed, straight)
    single = caustica.render(scene, radius_schedule="global")
    parts = []
    for k in range(3):
        part = tmp_path / f"part{k}.exr"
        caustica.render(scene, radius_schedule="global", shard=(k, 3), checkpoint=part)
        parts.append(part)
    assert np.array_equal(caustica.merge(parts[::-1]), single)
    with pytest.raises(caustica.RenderError, match="missing shards"):
        caustica.merge(parts[:2])
