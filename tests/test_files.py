"""The one reader of every file and the checks of every output (morphevo.files, docs/limits.md)."""

from __future__ import annotations

import os
import re
import threading
from pathlib import Path

import pytest

from morphevo.errors import MorphevoError
from morphevo.files import check_output, check_output_folder, read_bytes, read_head, read_text


def test_a_regular_file_is_read_whole_up_to_its_limit(tmp_path):
    path = tmp_path / "f.json"
    path.write_bytes(b"x" * 100)
    assert read_bytes(path, "body", limit=100) == b"x" * 100
    assert read_text(path, "body") == "x" * 100
    assert read_head(path, "database", 4) == b"xxxx"
    with pytest.raises(MorphevoError, match=r"f.json: larger than a body file can be \(99 bytes"):
        read_bytes(path, "body", limit=99)


@pytest.mark.parametrize(
    ("special", "kind"),
    [
        ("/dev/zero", "a device"),
        ("/dev/urandom", "a device"),
        ("/dev/null", "a device"),
        ("{fifo}", "a FIFO"),
    ],
)
def test_devices_and_fifos_are_refused_without_reading_or_waiting(tmp_path, special, kind):
    os.mkfifo(tmp_path / "fifo")
    path = special.format(fifo=tmp_path / "fifo")
    for read in (lambda: read_bytes(path, "body"), lambda: read_head(path, "database", 16)):
        with pytest.raises(MorphevoError, match=f"cannot read .* file \\(it is {kind}"):
            read()


def test_a_folder_is_refused(tmp_path):
    with pytest.raises(
        MorphevoError, match=r"cannot read settings file \(it is a folder, not a regular file\)"
    ):
        read_text(tmp_path, "settings")


def test_a_file_that_grows_while_read_is_cut_at_its_limit(tmp_path):
    """A stream without end in a regular file: what a writer appends beyond the limit is never read."""
    path = tmp_path / "growing.json"
    path.write_bytes(b"x" * 10)
    stop = threading.Event()

    def grow() -> None:
        with path.open("ab") as handle:
            while not stop.is_set():
                handle.write(b"x" * 4096)
                handle.flush()

    writer = threading.Thread(target=grow)
    writer.start()
    try:
        while path.stat().st_size < 100_000:
            pass
        with pytest.raises(MorphevoError, match="larger than a body file can be"):
            read_bytes(path, "body", limit=50_000)
    finally:
        stop.set()
        writer.join()


def test_outputs_that_are_special_files_or_cannot_be_written_are_refused(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "file").write_text("x")
    refused = {
        "/dev/null": "it is a device, not a CSV file",
        str(tmp_path / "fifo"): "it is a FIFO (a named pipe), not a CSV file",
        str(tmp_path): "is a folder, not a CSV file",
        f"{tmp_path}/file/x.csv": "is not a folder",
        "/proc/x.csv": "cannot write /proc/x.csv",
        "/proc/self/status": "cannot write /proc/self/status",
        "/sys/x.csv": "cannot write /sys/x.csv",
        f"{tmp_path}/{'n' * 300}.csv": "(File name too long)",
        f"{tmp_path}/new/{'n' * 300}.csv": "(File name too long)",
    }
    for path, message in refused.items():
        with pytest.raises(MorphevoError, match=re.escape(message)):
            check_output(path, "CSV file", make_folders=True)
    assert check_output(tmp_path / "new.csv", "CSV file") == tmp_path / "new.csv"
    assert check_output(tmp_path / "a" / "b" / "new.csv", "CSV file", make_folders=True)
    assert check_output(tmp_path / "file", "CSV file") == tmp_path / "file"  # an existing one, kept
    kept = sorted(p.name for p in tmp_path.iterdir())
    assert kept == ["fifo", "file"] and (tmp_path / "file").read_text() == "x"  # what was made, removed


def test_output_folders_that_cannot_be_written_or_hold_special_files_are_refused(tmp_path):
    (tmp_path / "file").write_text("x")
    piped = tmp_path / "job" / "trajectories" / "a"
    piped.mkdir(parents=True)
    os.mkfifo(piped / "1_0_input_xy_theta_morphMeasures.csv")
    refused = {
        "/proc/x": "cannot write in /proc",
        "/sys/x": "cannot write in /sys",
        str(tmp_path / "file"): "exists and is not a folder",
        str(tmp_path / "file" / "x"): "is not a folder",
        str(tmp_path / "job"): "1_0_input_xy_theta_morphMeasures.csv in it is not a regular file",
        str(tmp_path / "new" / ("n" * 300) / "deeper"): "File name too long",
    }
    for path, message in refused.items():
        with pytest.raises(MorphevoError, match=re.escape(message)):
            check_output_folder(path, "output folder")
    for path in (tmp_path / "new" / "deeper", tmp_path / "job" / "trajectories" / "b"):
        assert check_output_folder(path, "output folder") == path and not path.exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes in any folder whatever its mode")
def test_a_folder_without_write_permission_is_refused(tmp_path):
    locked = Path(tmp_path / "locked")
    locked.mkdir()
    locked.chmod(0o555)
    with pytest.raises(MorphevoError, match="cannot write"):
        check_output(locked / "x.csv", "CSV file")
    with pytest.raises(MorphevoError, match="cannot write in"):
        check_output_folder(locked / "x", "output folder")
