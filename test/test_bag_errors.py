"""Bad bags: every case ends in a BagError (CLI: ``ssmr: error:``, exit 2), nothing half-written.

Cases: a missing topic (the message lists the bag's topics), a truncated or
corrupt bag (cut files, random bytes, flipped bytes), an empty bag, timestamps out of
order. Plus fuzzing: arbitrary truncations and byte flips of a sample bag are refused with a
message naming the bag and the damage, or read as the original but for what was damaged.
"""

from __future__ import annotations

from pathlib import Path
import shutil
import subprocess
import sys

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from ssmr_control.cli.main import main
from ssmr_control.evaluation.run import evaluate
from ssmr_control.io.bag import Bag, BagError
from ssmr_control.io.bag_run import load_run
from ssmr_control.io.bag_write import write_run_bag

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "bags" / "table2_case3"
SAMPLE_DB3 = REPO / "bags" / "table2_case3_sqlite3"


def _line(n: int = 40) -> tuple[np.ndarray, ...]:
    t = np.arange(n) * 0.05
    return t, 0.1 * t, np.zeros(n), np.zeros(n)


def _eval(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    rc = main(["eval", *map(str, args)])
    out = capsys.readouterr()
    return rc, out.out, out.err


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _storage_file(bag: Path) -> Path:
    return next(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))


def test_missing_path(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = _eval(capsys, tmp_path / "nope")
    assert rc == 2 and "no such bag" in err and out == ""


def test_directory_that_is_not_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "notes.txt").write_text("hello")
    rc, _, err = _eval(capsys, tmp_path / "d")
    assert rc == 2 and "not a rosbag2 bag: no metadata.yaml" in err


def test_zero_byte_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "run.mcap"
    f.write_bytes(b"")
    rc, _, err = _eval(capsys, f)
    assert rc == 2 and "empty" in err


def test_bag_without_messages(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_run_bag(tmp_path / "empty", *(np.zeros(0),) * 4)
    rc, _, err = _eval(capsys, tmp_path / "empty")
    assert rc == 2 and "the bag is empty: no messages" in err and "/odom" in err


def test_missing_topic_lists_the_topics(capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = _eval(capsys, SAMPLE, "--odom-topic", "/robot/odom")
    assert rc == 2
    assert "no odom topic '/robot/odom'" in err
    for topic in (
        "/odom [nav_msgs/msg/Odometry]",
        "/imu",
        "/cmd_vel",
        "/controller/status",
        "/controller/mission",
    ):
        assert topic in err


def test_topic_of_the_wrong_type(capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = _eval(capsys, SAMPLE, "--odom-topic", "/imu")
    assert rc == 2 and "has type sensor_msgs/msg/Imu, expected nav_msgs/msg/Odometry" in err


def test_bag_without_odometry(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    subprocess.run(
        [
            str(Path(sys.executable).parent / "rosbags-convert"),
            "--src",
            str(SAMPLE),
            "--dst",
            str(tmp_path / "noodom"),
            "--dst-storage",
            "mcap",
            "--exclude-topic",
            "/odom",
        ],
        check=True,
        capture_output=True,
    )
    rc, _, err = _eval(capsys, tmp_path / "noodom")
    assert rc == 2 and "no nav_msgs/msg/Odometry topic" in err and "/imu" in err


@pytest.mark.parametrize("fraction", [0.0001, 0.3, 0.7, 0.999])
def test_truncated_mcap(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], fraction: float
) -> None:
    bag = _copy(SAMPLE, tmp_path / "cut")
    f = _storage_file(bag)
    data = f.read_bytes()
    f.write_bytes(data[: max(1, int(len(data) * fraction))])
    tum, plots = tmp_path / "out.tum", tmp_path / "plots"
    rc, out, err = _eval(capsys, bag, "--export-tum", tum, "--plot-dir", plots, "--json")
    assert rc == 2 and out == ""
    assert "truncated or corrupt" in err
    assert not tum.exists() and not plots.exists()  # nothing written half-way


@pytest.mark.parametrize("name", ["x.mcap", "x.db3"])
def test_random_bytes(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str) -> None:
    f = tmp_path / name
    f.write_bytes(np.random.default_rng(0).bytes(5000))
    rc, _, err = _eval(capsys, f)
    assert rc == 2 and "cannot open the bag" in err


def test_truncated_sqlite3(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = _copy(SAMPLE_DB3, tmp_path / "cut")
    f = _storage_file(bag)
    f.write_bytes(f.read_bytes()[:6000])
    rc, _, err = _eval(capsys, bag)
    assert rc == 2 and "ssmr: error:" in err and "cut" in err


def test_corrupt_metadata(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = _copy(SAMPLE, tmp_path / "meta")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unbalanced\n")
    rc, _, err = _eval(capsys, bag)
    assert rc == 2 and "cannot open the bag" in err


def test_header_stamps_out_of_order(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    t, x, y, th = _line()
    offsets = [0] * len(t)
    offsets[20] = -2_000_000_000  # message 20 stamped 2 s in the past
    write_run_bag(tmp_path / "ooo", t, x, y, th, stamp_offsets_ns=offsets)
    rc, _, err = _eval(capsys, tmp_path / "ooo")
    assert (
        rc == 2 and "timestamps out of order: message 20" in err and "/odom header stamps" in err
    )


def test_metadata_lost_reads_the_storage_file(tmp_path: Path) -> None:
    bag = _copy(SAMPLE, tmp_path / "nometa")
    (bag / "metadata.yaml").unlink()
    with Bag(bag) as b:
        assert b.topics["/odom"].count > 100


def test_no_traceback_from_the_console(tmp_path: Path) -> None:
    """The installed entry point: exit 2, one line, no traceback."""
    f = tmp_path / "junk.mcap"
    f.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 100)
    p = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from ssmr_control.cli.main import main; sys.exit(main())",
            "eval",
            str(f),
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.startswith("ssmr: error:") and "Traceback" not in p.stderr


#: What a damaged bag may be refused for: each message names the bag and one of these.
DAMAGE = (
    "cannot open the bag",
    "cannot read messages",
    "corrupt message",
    "timestamps out of order",
    "truncated or corrupt",
    "the bag is empty",
    "has no messages",
    "is non-finite",
    "the mission recorded in the bag is invalid",
    "no nav_msgs/msg/Odometry topic",
)


@pytest.fixture(scope="module")
def originals() -> dict[Path, object]:
    return {src: load_run(src).run for src in (SAMPLE, SAMPLE_DB3)}


def _damaged_run(bag: Path):
    """The loaded run of a damaged bag, or ``None`` when it is refused (with a message that
    names the bag and the damage: checked here)."""
    try:
        return load_run(bag)
    except BagError as exc:
        msg = str(exc)
        assert str(bag) in msg, msg
        assert any(d in msg for d in DAMAGE), msg
        return None


def _evaluates(loaded) -> None:
    """The evaluation of what was read either works or refuses with its own error."""
    from ssmr_control.evaluation.run import EvaluationError

    try:
        evaluate(loaded.run, loaded.mission.waypoints if loaded.mission else None)
    except EvaluationError:
        pass


def test_a_flipped_byte_inside_a_compressed_chunk_is_refused_naming_the_bag(
    tmp_path: Path,
) -> None:
    """The fuzzing below rarely lands in a zstd chunk; this one does (middle of the file)."""
    bag = _copy(SAMPLE, tmp_path / "chunk")
    f = _storage_file(bag)
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0xFF
    f.write_bytes(bytes(data))
    with pytest.raises(BagError) as err:
        load_run(bag)
    assert str(err.value).startswith(f"{bag}: cannot read messages:") and "Zstandard" in str(
        err.value
    )


def test_a_zeroed_record_byte_that_ends_a_chunk_early_is_refused_not_read_short(
    tmp_path: Path,
) -> None:
    """A byte of an uncompressed chunk's record set to 0 (found by the fuzzing below): the
    reader then stopped reading that chunk without an error, and 8 odometry and 16 IMU samples
    were silently missing. The bag's own message counts tell, and the bag is refused."""
    bag = _copy(SAMPLE, tmp_path / "short")
    f = _storage_file(bag)
    data = bytearray(f.read_bytes())
    data[int(0.390625 * len(data))] = 0
    f.write_bytes(bytes(data))
    with pytest.raises(BagError) as err:
        load_run(bag)
    msg = str(err.value)
    assert msg.startswith(f"{bag}: cannot read messages: topic /")
    assert "the bag lists 22" in msg and "could be read (a damaged record)" in msg


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.floats(0.0, 1.0), st.sampled_from([SAMPLE, SAMPLE_DB3]))
def test_fuzzed_truncations_are_refused_or_lose_only_the_tail(
    tmp_path_factory: pytest.TempPathFactory, originals: dict, fraction: float, src: Path
) -> None:
    bag = _copy(src, tmp_path_factory.mktemp("fuzz") / "b")
    f = _storage_file(bag)
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * fraction)])
    loaded = _damaged_run(bag)
    if loaded is None:
        return
    run, o = loaded.run, originals[src]
    n = run.t.size
    assert 0 < n <= o.t.size  # a prefix of the odometry, exactly
    assert run.t_origin_ns == o.t_origin_ns
    np.testing.assert_array_equal(run.t, o.t[:n])
    np.testing.assert_array_equal(run.x, o.x[:n])
    np.testing.assert_array_equal(run.theta, o.theta[:n])
    _evaluates(loaded)


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.lists(
        st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.integers(0, 255)),
        min_size=1,
        max_size=8,
    ),
    st.sampled_from([SAMPLE, SAMPLE_DB3]),
)
def test_fuzzed_byte_flips_are_refused_or_change_at_most_one_sample_each(
    tmp_path_factory: pytest.TempPathFactory, originals: dict, flips: list, src: Path
) -> None:
    bag = _copy(src, tmp_path_factory.mktemp("flip") / "b")
    f = _storage_file(bag)
    data = bytearray(f.read_bytes())
    for where, value in flips:
        data[int(where * len(data))] = value
    f.write_bytes(bytes(data))
    loaded = _damaged_run(bag)
    if loaded is None:
        return
    run, o = loaded.run, originals[src]
    # A flipped byte is in one message at most: the odometry read is the original's, but for
    # as many samples as there were flips (changed, or dropped as non-finite).
    assert o.t.size - len(flips) <= run.t.size <= o.t.size
    assert (
        np.all(np.isfinite(run.x)) and np.all(np.isfinite(run.y)) and np.all(np.diff(run.t) >= 0)
    )
    if run.t.size == o.t.size:
        changed = int(
            np.count_nonzero(
                (run.x != o.x) | (run.y != o.y) | (run.theta != o.theta) | (run.t != o.t)
            )
        )
        assert changed <= len(flips), changed
    _evaluates(loaded)
