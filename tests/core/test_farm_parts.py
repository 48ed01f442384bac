"""Frame farm pieces that need neither bpy nor a cluster: output validation for --resume, the
one-line failure messages, the options' bounds, and the CLI's refusals (exit 2, one line)."""
import struct
import zlib

import pytest

from textart_addon.cli.command import main
from textart_addon.core.errors import InputError
from textart_addon.farm.cli import failure_message, frame_ranges
from textart_addon.farm.options import FarmOptions
from textart_addon.farm.outputs import output_complete, frame_complete


def _png(w=2, h=1):
    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))
    raw = b"".join(b"\0" + b"\xff" * (3 * w) for _ in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def test_output_complete_accepts_whole_files_only(tmp_path):
    svg = tmp_path / "a.svg"
    svg.write_text('<?xml version="1.0"?>\n<svg xmlns="http://www.w3.org/2000/svg"><g/></svg>\n')
    assert output_complete("svg", str(svg))
    svg.write_text('<?xml version="1.0"?>\n<svg xmlns="http://www.w3.org/2000/svg"><g>')
    assert not output_complete("svg", str(svg))            # cut mid-file
    svg.write_text('<html/>')
    assert not output_complete("svg", str(svg))
    ps = tmp_path / "a.ps"
    ps.write_text("%!PS-Adobe-3.0\nshowpage\n%%Trailer\n%%EOF\n")
    assert output_complete("ps", str(ps))
    ps.write_text("%!PS-Adobe-3.0\nshowpage\n")
    assert not output_complete("ps", str(ps))
    png = tmp_path / "a.png"
    data = _png()
    png.write_bytes(data)
    assert output_complete("png", str(png))
    for cut in (len(data) - 1, len(data) - 12, 40):
        png.write_bytes(data[:cut])
        assert not output_complete("png", str(png)), cut
    bad = bytearray(data)
    bad[40] ^= 0xFF                                         # a flipped byte inside IDAT
    png.write_bytes(bytes(bad))
    assert not output_complete("png", str(png))
    assert not output_complete("svg", str(tmp_path / "missing.svg"))


def test_frame_complete_needs_every_output(tmp_path):
    class A:
        svg = str(tmp_path / "f_####.svg")
        ps = None
        png = str(tmp_path / "f_####.png")
    (tmp_path / "f_0007.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg"/>')
    assert not frame_complete(A, 7)
    (tmp_path / "f_0007.png").write_bytes(_png())
    assert frame_complete(A, 7) and not frame_complete(A, 8)


def test_failure_messages_group_frames():
    assert frame_ranges([7, 1, 2, 3, 9, 10]) == "1-3, 7, 9-10"
    msg = failure_message({4: "no surface", 1: "bad file", 2: "bad file", 3: "bad file"})
    assert msg == "frames 1-3: bad file; frame 4: no surface"


def test_options_bounds():
    assert FarmOptions(workers=2).retries == 2 and FarmOptions().workers is None
    for kw in ({"workers": 0}, {"retries": -1}, {"connect_timeout": 0},
               {"workers": 2, "scheduler": "tcp://127.0.0.1:8786"}):
        with pytest.raises(InputError):
            FarmOptions(**kw)


@pytest.mark.parametrize("argv, words", [
    (["--model", "teapot", "--svg", "{d}/a.svg", "--workers", "2"], "give --frames RANGE"),
    (["--model", "teapot", "--svg", "{d}/a.svg", "--resume"], "give --frames RANGE"),
    (["--model", "teapot", "--svg", "{d}/a.svg", "--workers", "0"], "--workers must be at least 1"),
])
def test_cli_refusals_one_line(argv, words, tmp_path, capsys):
    rc = main([a.format(d=tmp_path) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("textart: error: ") and words in err[0]
    assert list(tmp_path.iterdir()) == []
