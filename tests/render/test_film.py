"""The PNG on disk is always complete: atomic writes, partial images every 5%."""
import io
import os

import numpy as np
import pytest
from PIL import Image

from rtpy.lua.runtime import load_scene
from rtpy.render import film, loop
from rtpy.render.film import PngStream, to_8bit, write_png
from rtpy.render.options import RenderOptions
from rtpy.render.progress import Progress

SCENE = """
root = gr.node('root')
s = gr.nh_sphere('s', {0, 0, 0}, 1)
s:set_material(gr.material({0.5, 0.5, 0.5}, {0, 0, 0}, 0))
root:add_child(s)
gr.render(root, 'out.png', 8, 40, {0, 0, 5}, {0, 0, -1}, {0, 1, 0}, 40, {1, 1, 1}, {})
"""


def test_to_8bit_clamps_and_rounds():
    assert to_8bit(np.array([-1.0, 0.0, 0.5 / 255, 0.4999, 1.0, 7.0])).tolist() == [0, 0, 1, 127, 255, 255]


def test_write_png_replaces_atomically_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "img.png"
    write_png(path, np.zeros((4, 5, 3)))
    write_png(path, np.ones((4, 5, 3)))
    assert np.asarray(Image.open(path)).min() == 255
    assert [p.name for p in tmp_path.iterdir()] == ["img.png"]


def test_a_failed_write_keeps_the_old_image(tmp_path, monkeypatch):
    path = tmp_path / "img.png"
    write_png(path, np.zeros((4, 5, 3)))
    before = path.read_bytes()
    real_fdopen = os.fdopen

    class HalfWritten:  # the disk fills up in the middle of the file
        def __init__(self, fd, mode):
            self.f = real_fdopen(fd, mode)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

        def write(self, data):
            self.f.write(data[:len(data) // 2])
            raise OSError("disk full")
    monkeypatch.setattr(film.os, "fdopen", HalfWritten)
    with pytest.raises(OSError):
        write_png(path, np.ones((4, 5, 3)))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["img.png"]


@pytest.mark.parametrize("width, height", [(1, 5), (23, 37), (64, 3), (1, 1), (2500, 200)])
def test_png_stream_decodes_to_the_rows_so_far_and_black_below(tmp_path, width, height):
    rng = np.random.default_rng(width * height)
    # outside [0, 1] too, so the 8-bit rows hold 0 and 255 beside each other (the Sub
    # filter's differences wrap modulo 256)
    rgb = rng.uniform(-0.5, 1.5, (height, width, 3))
    path = tmp_path / "img.png"
    png = PngStream(path, width, height)
    cuts = [0, *sorted(rng.integers(0, height + 1, 3).tolist()), height]  # empty bands too
    for lo, hi in zip(cuts, cuts[1:]):
        png.add_rows(rgb[lo:hi])
        png.write()
        with Image.open(path) as im:
            assert (im.mode, im.size) == ("RGB", (width, height))
            got = np.asarray(im)
        assert np.array_equal(got[:hi], to_8bit(rgb[:hi]))
        assert not got[hi:].any()
    assert [p.name for p in tmp_path.iterdir()] == ["img.png"]


def test_partial_images_every_five_percent_unless_f(tmp_path, monkeypatch):
    scene = tmp_path / "scene.lua"
    scene.write_text(SCENE)
    job = load_scene(scene, echo=lambda *a: None)[0]
    out = tmp_path / "out.png"
    writes = []  # rows rendered in each image on disk, read back after each write
    real_write = film.PngStream.write

    def spy(self):
        real_write(self)
        with Image.open(out) as im:
            writes.append(int(np.asarray(im).any(axis=(1, 2)).sum()))
    monkeypatch.setattr(film.PngStream, "write", spy)
    stream = io.StringIO()
    image, _ = loop.render(job, RenderOptions(), out, Progress("x", stream=stream))
    assert len(writes) == 20  # 19 partial images, then the finished one
    assert writes == sorted(writes) and writes[0] == 2 and writes[-1] == 40
    assert stream.getvalue().split() == [f"{p}%" for p in range(5, 101, 5)]
    with Image.open(out) as im:
        assert np.array_equal(np.asarray(im), to_8bit(image))
    writes.clear()
    loop.render(job, RenderOptions(partial_writes=False), out)
    assert len(writes) == 1


def test_two_checks_of_the_same_new_folder_at_once_do_not_trip_each_other(tmp_path):
    """check_writable tries the folders to make inside a scratch folder of its own:
    before, it made the real ones and took them back, and eight renders into one new
    folder at once failed with 'File exists', 'No such file' or 'Directory not empty'."""
    from concurrent.futures import ThreadPoolExecutor
    target = tmp_path / "fresh" / "sub"

    def check(i):
        for _ in range(20):
            film.check_writable(target / f"{i}.png")
    with ThreadPoolExecutor(8) as pool:
        list(pool.map(check, range(8)))  # (raises the first failure)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_loop_of_links_is_refused(tmp_path):
    (tmp_path / "l1").symlink_to("l2")
    (tmp_path / "l2").symlink_to("l1")
    with pytest.raises(OSError, match="a loop of links"):
        film.check_writable(tmp_path / "l1")
    assert (tmp_path / "l1").is_symlink()


def test_an_image_written_into_a_pipe_arrives_whole(tmp_path):
    """A FIFO (as /dev/stdout piped, or a device) is written into by its own name, every
    image in turn, with no partial writes and no file swapped in for it."""
    import threading
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()), daemon=True)
    reader.start()
    assert film.is_stream(fifo)
    film.write_png(fifo, np.full((2, 3, 3), 0.5))
    reader.join(10)
    assert fifo.is_fifo() and Image.open(io.BytesIO(got[0])).size == (3, 2)
