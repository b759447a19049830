"""Recording files without ROS processes: the writer's chunk bounds, the readers on a file cut
anywhere, repair, the seeking readers (rosbags, mcap) on a closed file without repair, and the
foreign, truncated-header and corrupt files (one error naming the file, exit 2 from the command
line).  Messages are serialized with rclpy's serializer in this process; no node is started."""
import json
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aero_struct.checks import InputError
from analysis import recording
from analysis.recording import RecordingError

pytest.importorskip("rclpy")
from rclpy.serialization import serialize_message  # noqa: E402

from aero_struct.nodes import protocol as P  # noqa: E402

BIN = Path(sys.executable).parent
PARAMS = {"ustar": 7.0, "note": "recording test"}


def state_values(i: int) -> dict:
    """Distinct, exactly representable values for window i."""
    return dict(q=[0.001 * i, -0.5 + i / 1024.0, 0.25 * (i % 7)], qd=[i / 8.0, -i / 16.0, 1.0 + i],
                v=i / 32.0, power=(i / 64.0) ** 2, f=[1.0 + i, 2.0 - i, 3.0 * i],
                coupling_iterations=1 + i % 4, interface_residual=1e-12 * i)


def state(i: int) -> bytes:
    from std_msgs.msg import Header

    from aeroharvest_msgs.msg import CommittedState

    return serialize_message(CommittedState(header=Header(stamp=P.stamp(0.2 * i)), step=i, tau=0.2 * i,
                                            **state_values(i)))


def clock(i: int) -> bytes:
    from rosgraph_msgs.msg import Clock

    return serialize_message(Clock(clock=P.stamp(0.2 * i)))


def check_states(st, n: int) -> None:
    np.testing.assert_array_equal(st.step, np.arange(1, n + 1))
    np.testing.assert_array_equal(st.tau, 0.2 * np.arange(1, n + 1))
    for key in ("q", "qd", "v", "power", "f", "coupling_iterations", "interface_residual"):
        expect = np.array([state_values(i)[key] for i in range(1, n + 1)]).reshape(getattr(st, key).shape)
        np.testing.assert_array_equal(getattr(st, key), expect, err_msg=key)


def chunk_spans(path: Path) -> list[tuple[int, int]]:
    """(start, end) byte offsets of every Chunk record, from the summary (mcap's seeking reader)."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        idx = make_reader(fh).get_summary().chunk_indexes
    return [(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length) for c in idx]


def write_states(bag_dir: Path, n: int, **kw) -> recording.BagWriter:
    """A closed recording of n windows (a Clock and a CommittedState each)."""
    w = recording.BagWriter(bag_dir, {P.CLOCK: P.TOPIC_TYPES[P.CLOCK], P.STATE: P.TOPIC_TYPES[P.STATE]},
                            info={"parameters": json.dumps(PARAMS)}, **kw)
    for i in range(1, n + 1):
        w.write(P.CLOCK, clock(i), 1000 + 2 * i)
        w.write(P.STATE, state(i), 1001 + 2 * i)
    w.close(reason="test")
    return w


# ------------------------------------------------------------------------------------------------
# the writer's chunk bounds


def sizes_while_writing(w, payloads) -> list[tuple[int, int]]:
    """(complete chunks, file size) after each message."""
    out = []
    for data in payloads:
        w.write(P.STATE, data, 1000)
        out.append((w.chunks, w.path.stat().st_size))
    return out


RECORD = 31 + len(state(1))  # a message record: opcode, length, channel, sequence, two times, payload


@pytest.mark.parametrize("bound, per_chunk", [
    ({"chunk_messages": 4}, 4),
    ({"chunk_sim_time": 1.0}, 6),            # states 0.2 tau apart: the sixth spans 1.0 tau from the first
    ({"chunk_bytes": 4 * RECORD + 1}, 5),    # the fifth record reaches it
], ids=["messages", "sim-time", "bytes"])
def test_a_chunk_is_closed_and_flushed_exactly_at_its_bound(tmp_path, bound, per_chunk):
    w = recording.BagWriter(tmp_path / "b", {P.STATE: P.TOPIC_TYPES[P.STATE]}, **bound)
    payloads = [state(i) for i in range(1, 3 * per_chunk + 3)]
    assert {31 + len(d) for d in payloads} == {RECORD}
    seen = sizes_while_writing(w, payloads)
    assert [c for c, _ in seen] == [(i + 1) // per_chunk for i in range(len(payloads))]
    grew = [i + 1 for i in range(1, len(seen)) if seen[i][1] != seen[i - 1][1]]
    assert grew == [per_chunk * k for k in (1, 2, 3)]  # the file grows by whole chunks only
    w.close(reason="test")
    from mcap.reader import make_reader

    with open(w.path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert [c.compression for c in summary.chunk_indexes] == ["zstd"] * 4
    info = recording.info(w.dir)
    assert info["chunks"] == 4 and info["message_count"] == len(payloads) and info["compression"] == ["zstd"]


def test_the_writer_refuses_bad_options(tmp_path):
    topics = {P.STATE: P.TOPIC_TYPES[P.STATE]}
    with pytest.raises(ValueError, match="compression must be one of zstd, lz4, none"):
        recording.BagWriter(tmp_path / "a", topics, compression="gzip")
    with pytest.raises(ValueError, match="chunk bounds must be positive"):
        recording.BagWriter(tmp_path / "b", topics, chunk_messages=0)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_every_compression_reads_back(tmp_path, compression):
    write_states(tmp_path / "b", 30, compression=compression, chunk_messages=8)
    check_states(recording.committed_states(tmp_path / "b"), 30)
    info = recording.info(tmp_path / "b")
    assert info["compression"] == [compression] and info["chunks"] == 8


# ------------------------------------------------------------------------------------------------
# a closed recording opens everywhere without repair


def test_a_closed_recording_opens_with_rosbags_and_the_mcap_seeking_reader(tmp_path):
    bag_dir = tmp_path / "bag"
    n = 100
    w = write_states(bag_dir, n, chunk_messages=30)
    st = recording.committed_states(bag_dir)
    check_states(st, n)
    assert not st.truncated
    info = recording.info(bag_dir)
    assert info["finalised"] and info["status"] == "closed" and info["end"] == {"reason": "test"}
    assert info["chunks"] == 7 and info["message_count"] == 2 * n
    assert recording.run_metadata(bag_dir)["parameters"] == PARAMS

    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    with Reader(bag_dir) as r:
        assert {c.topic: c.msgcount for c in r.connections} == {P.STATE: n, P.CLOCK: n}
    with AnyReader([bag_dir]) as r:  # also checks the stored RIHS01 hashes against the schemas
        conns = [c for c in r.connections if c.topic == P.STATE]
        got = [r.deserialize(raw, c.msgtype) for c, _, raw in r.messages(connections=conns)]
    assert [s.step for s in got] == list(range(1, n + 1))
    assert all(list(s.f) == state_values(s.step)["f"] for s in got)

    from mcap.reader import SeekingReader, make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(w.path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert isinstance(reader, SeekingReader)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 2 * n and summary.statistics.chunk_count == 7
        by_topic = {summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()}
        assert by_topic == {P.STATE: n, P.CLOCK: n}
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        for c in summary.chunk_indexes:  # a message index per channel after every chunk
            assert c.compression == "zstd" and set(c.message_index_offsets) == set(summary.channels)
        assert {m.name for m in summary.metadata_indexes} == {"aeroharvest", "aeroharvest_end", "rosbag2"}
        msgs = [(ch.topic, m.sequence, m.publish_time) for _, ch, m in reader.iter_messages()]
        assert msgs == [(t, i, round(0.2 * i * 1e9)) for i in range(1, n + 1) for t in (P.CLOCK, P.STATE)]
        decoded = [d.step for _, _, _, d in reader.iter_decoded_messages(topics=[P.STATE])]
        assert decoded == list(range(1, n + 1))
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert json.loads(meta["aeroharvest"]["parameters"]) == PARAMS
    assert "serialized_metadata" in meta["rosbag2"]


# ------------------------------------------------------------------------------------------------
# a file cut anywhere: exactly its complete chunks


def test_a_file_cut_anywhere_reads_exactly_its_complete_chunks(tmp_path):
    per = 5
    w = recording.BagWriter(tmp_path / "full", {P.STATE: P.TOPIC_TYPES[P.STATE]},
                            info={"parameters": "{}"}, chunk_messages=per)
    for i in range(1, 24):   # four full chunks and one of three, closed by close()
        w.write(P.STATE, state(i), 1000 + i)
    w.close(reason="test")
    raw = w.path.read_bytes()
    spans = chunk_spans(w.path)
    ends = [e for _, e in spans]
    assert len(ends) == 5
    header_end = 17 + struct.unpack_from("<Q", raw, 9)[0]
    meta_end = header_end + 9 + struct.unpack_from("<Q", raw, header_end + 1)[0]
    assert raw[header_end] == 0x0C and meta_end <= spans[0][0]  # the run information precedes every chunk
    from mcap.reader import make_reader

    with open(w.path, "rb") as fh:
        end_index = [m for m in make_reader(fh).get_summary().metadata_indexes if m.name == "aeroharvest_end"]
    end_end = end_index[0].offset + end_index[0].length
    cut_dir = tmp_path / "cut"
    cut_dir.mkdir()
    cut = cut_dir / "cut.mcap"
    near = {s for e in [header_end, meta_end, *ends] for s in range(e - 40, e + 41)}
    sizes = sorted({s for s in near | set(range(0, len(raw), 7)) | {len(raw) - 1} if 0 <= s < len(raw)})
    for size in sizes:
        cut.write_bytes(raw[:size])
        if size < header_end:
            for fn in (recording.info, recording.committed_states, recording.run_metadata):
                with pytest.raises(RecordingError, match=r"truncated inside its MCAP header"):
                    fn(cut_dir)
            continue
        complete = sum(1 for e in ends if e <= size)
        steps = list(range(1, min(per * complete, 23) + 1))
        st = recording.committed_states(cut_dir)
        np.testing.assert_array_equal(st.step, steps, err_msg=str(size))
        assert st.truncated
        assert [m.sequence for m in recording.read_raw(cut_dir)] == steps
        assert [m.step for _, _, m in recording.read_messages(cut_dir)] == steps
        info = recording.info(cut_dir)
        assert info["chunks"] == complete and not info["finalised"]
        assert (info["end"] is not None) == (size >= end_end)  # the end record follows the last chunk
        if size >= meta_end:
            assert recording.run_metadata(cut_dir)["parameters"] == {}
        else:
            with pytest.raises(RecordingError, match="no aeroharvest run information"):
                recording.run_metadata(cut_dir)
    cut.write_bytes(raw)
    assert not recording.committed_states(cut_dir).truncated and len(recording.committed_states(cut_dir)) == 23


def test_repair_of_a_cut_file_keeps_every_complete_chunk(tmp_path):
    w = write_states(tmp_path / "full", 60, chunk_messages=20)   # 6 chunks
    spans = chunk_spans(w.path)
    src = tmp_path / "killed"
    src.mkdir()
    (src / "killed.mcap").write_bytes(w.path.read_bytes()[:spans[4][1] - 1])  # inside the fifth chunk
    assert recording.info(src)["chunks"] == 4
    fixed = recording.repair(src, tmp_path / "fixed")
    assert fixed["finalised"] and fixed["message_count"] == 80 and fixed["end"]["reason"] == "repaired"
    assert fixed["end"]["source_truncated"] == "True"
    check_states(recording.committed_states(tmp_path / "fixed"), 40)
    assert recording.run_metadata(tmp_path / "fixed")["parameters"] == PARAMS
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / "fixed") as r:
        assert {c.topic: c.msgcount for c in r.connections} == {P.STATE: 40, P.CLOCK: 40}
    # the same topics, types, log and publish times, sequences and bytes
    assert list(recording.read_raw(tmp_path / "fixed")) == list(recording.read_raw(src))


def test_finalise_replaces_an_unclosed_recording_by_its_repaired_copy_in_place(tmp_path):
    """What the launcher does with the recording of a killed recorder (analysis.launch)."""
    bag = tmp_path / "bag"
    w = recording.BagWriter(bag, {P.CLOCK: P.TOPIC_TYPES[P.CLOCK], P.STATE: P.TOPIC_TYPES[P.STATE]},
                            info={"parameters": json.dumps(PARAMS)}, chunk_messages=20)
    for i in range(1, 51):  # 100 messages: 5 complete chunks, then the recorder 'dies' (never closed)
        w.write(P.CLOCK, clock(i), 1000 + 2 * i)
        w.write(P.STATE, state(i), 1001 + 2 * i)
    w.write(P.CLOCK, clock(51), 1102)  # in the open chunk, lost with it
    assert recording.recording_status(bag) == "recording" and not recording.info(bag)["finalised"]
    info = recording.finalise(bag)
    assert info["finalised"] and info["status"] == "closed" and info["message_count"] == 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]  # nothing beside it
    check_states(recording.committed_states(bag), 50)
    from rosbags.rosbag2 import Reader

    with Reader(bag) as r:
        assert {c.topic: c.msgcount for c in r.connections} == {P.STATE: 50, P.CLOCK: 50}
    assert recording.finalise(bag) is None  # closed: left as it is
    w._f.close()


def test_aeroharvest_repair_writes_the_finalised_copy(tmp_path, capsys):
    from analysis.cli import main

    w = write_states(tmp_path / "full", 60, chunk_messages=20)
    src = tmp_path / "run" / "bag"
    src.mkdir(parents=True)
    (src / "bag_0.mcap").write_bytes(w.path.read_bytes()[:chunk_spans(w.path)[2][1] + 7])  # 3 chunks and a bit
    assert main(["repair", str(tmp_path / "run"), str(tmp_path / "fixed"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["finalised"] and out["message_count"] == 60
    check_states(recording.committed_states(tmp_path / "fixed"), 30)
    assert main(["repair", str(tmp_path / "run"), str(tmp_path / "fixed")]) == 2  # never over a recording
    assert capsys.readouterr().err.strip() == f"aeroharvest: error: {tmp_path / 'fixed'} already exists"


def test_an_unchunked_file_reads_up_to_its_last_complete_message(tmp_path):
    """Files of the earlier writer (messages at the top level, as mcap's Writer writes them
    unchunked) read the same way, a cut one up to its last complete message."""
    from mcap.writer import Writer

    from analysis.recording.msgdefs import message_definition

    path = tmp_path / "old.mcap"
    ends = []
    with open(path, "wb") as fh:
        w = Writer(fh, use_chunking=False)
        w.start(profile="ros2", library="test")
        text = message_definition(P.TOPIC_TYPES[P.STATE])[0]
        sid = w.register_schema(P.TOPIC_TYPES[P.STATE], "ros2msg", text.encode())
        cid = w.register_channel(P.STATE, "cdr", sid)
        for i in range(1, 11):
            w.add_message(cid, 1000 + i, state(i), round(0.2 * i * 1e9), i)
            fh.flush()
            ends.append(fh.tell())
        w.finish()
    raw = path.read_bytes()
    check_states(recording.committed_states(path), 10)
    assert recording.info(path)["finalised"] and recording.info(path)["chunks"] == 0
    cut = tmp_path / "cut.mcap"
    for size in range(ends[6] - 3, ends[9] + 2):
        cut.write_bytes(raw[:size])
        check_states(recording.committed_states(cut), sum(1 for e in ends if e <= size))


# ------------------------------------------------------------------------------------------------
# foreign, truncated-header and corrupt files


@pytest.fixture(scope="module")
def closed(tmp_path_factory):
    """A closed recording of 60 windows in 13 chunks of 10 messages (RunInfo first), and its chunks."""
    from std_msgs.msg import Header

    from aeroharvest_msgs.msg import RunInfo

    bag_dir = tmp_path_factory.mktemp("closed") / "bag"
    w = recording.BagWriter(bag_dir, {P.RUN_INFO: P.TOPIC_TYPES[P.RUN_INFO], P.CLOCK: P.TOPIC_TYPES[P.CLOCK],
                                      P.STATE: P.TOPIC_TYPES[P.STATE]},
                            info={"parameters": json.dumps(PARAMS)}, chunk_messages=10)
    w.write(P.RUN_INFO, serialize_message(RunInfo(header=Header(stamp=P.stamp(0.0)), node="structure_node",
                                                  role="structure", parameters_json=json.dumps(PARAMS))), 1000)
    for i in range(1, 61):
        w.write(P.CLOCK, clock(i), 1000 + i)
        w.write(P.STATE, state(i), 1000 + i)
    w.close(reason="test")
    return bag_dir, w.path, chunk_spans(w.path)


def not_mcap(raw: bytes, spans) -> tuple[bytes, str]:
    return b"rosbag2 is a directory, this is a text file\n" * 20, r" is not an MCAP file$"


def header_cut(raw: bytes, spans) -> tuple[bytes, str]:
    return raw[:20], r": truncated inside its MCAP header \(20 bytes\)$"


def random_bytes_mid_chunk(raw: bytes, spans) -> tuple[bytes, str]:
    start, end = spans[6]  # a chunk in the middle of the file
    at = (start + 9 + 40 + 4 + end) // 2  # in the middle of its compressed records
    noise = np.random.default_rng(11).integers(0, 256, 16, dtype=np.uint8).tobytes()
    assert noise != raw[at:at + 16]
    return raw[:at] + noise + raw[at + 16:], rf": corrupt MCAP file at byte {start}: chunk "


def bad_chunk_crc(raw: bytes, spans) -> tuple[bytes, str]:
    start, _ = spans[6]
    crc_at = start + 9 + 24
    (crc,) = struct.unpack_from("<I", raw, crc_at)
    return raw[:crc_at] + struct.pack("<I", crc ^ 0x00010000) + raw[crc_at + 4:], \
        rf": corrupt MCAP file at byte {start}: chunk fails its CRC$"


CASES = [not_mcap, header_cut, random_bytes_mid_chunk, bad_chunk_crc]


def spoil(closed, tmp_path: Path, case, killed: bool = False) -> tuple[Path, Path, str]:
    """A copy of the closed recording with its MCAP file spoiled by `case`; with killed, the
    copy also lacks its last chunk and summary and says status: recording (a killed recorder)."""
    bag_dir, path, spans = closed
    out = tmp_path / f"{case.__name__}{'_killed' if killed else ''}" / "bag"
    shutil.copytree(bag_dir, out)
    raw = path.read_bytes()
    if killed:
        raw = raw[:spans[-1][0] + 30]
        meta = out / "metadata.yaml"
        meta.write_text(meta.read_text().replace("aeroharvest.status: closed", "aeroharvest.status: recording"))
    data, pattern = case(raw, spans)
    target = out / path.name
    target.write_bytes(data)
    return out, target, pattern


READERS = {
    "info": recording.info,
    "run_metadata": recording.run_metadata,
    "committed_states": recording.committed_states,
    "read_raw": lambda d: list(recording.read_raw(d)),
    "read_messages": lambda d: list(recording.read_messages(d)),
}


@pytest.mark.parametrize("killed", [False, True], ids=["closed", "killed"])
@pytest.mark.parametrize("case", CASES, ids=[c.__name__ for c in CASES])
def test_every_reader_refuses_a_foreign_or_corrupt_file_with_one_line_naming_it(closed, tmp_path, case, killed):
    bag_dir, target, pattern = spoil(closed, tmp_path, case, killed)
    for name, fn in READERS.items():
        with pytest.raises(RecordingError) as err:
            fn(bag_dir)
        msg = str(err.value)
        assert msg.startswith(str(target)) and "\n" not in msg, (name, msg)
        assert re.search(pattern, msg), (name, msg)
        assert isinstance(err.value, InputError)
    with pytest.raises(RecordingError, match=pattern):
        recording.repair(bag_dir, tmp_path / "fixed")
    assert not (tmp_path / "fixed").exists()  # refused before anything is written


def test_a_corrupt_summary_is_refused(closed, tmp_path):
    bag_dir, path, spans = closed
    out = tmp_path / "bag"
    shutil.copytree(bag_dir, out)
    raw = bytearray(path.read_bytes())
    summary_start = struct.unpack_from("<Q", raw, len(raw) - 8 - 20)[0]  # the footer's first field
    assert spans[-1][1] < summary_start < len(raw) - 8 - 29
    raw[summary_start + 10] ^= 0xFF  # inside the summary's first record (a schema's repeat)
    (out / path.name).write_bytes(bytes(raw))
    with pytest.raises(RecordingError, match=r"the summary fails its CRC$"):
        recording.info(out)


def test_a_missing_recording_is_refused_with_its_path(tmp_path):
    with pytest.raises(RecordingError, match=rf"^no recording at {tmp_path / 'nothing'}$"):
        recording.info(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(RecordingError, match=rf"^no \.mcap file in {tmp_path / 'empty'}$"):
        recording.committed_states(tmp_path / "empty")


COMMANDS = {"report": [], "compare": [], "replay": ["--domain-id", "199"], "repair": ["OUT"]}
SPOILED = [not_mcap, header_cut, random_bytes_mid_chunk]
SPOILED_IDS = ["not-mcap", "header-cut", "corrupt-chunk"]


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize("case", SPOILED, ids=SPOILED_IDS)
def test_the_commands_exit_2_with_one_line_naming_the_file(closed, tmp_path, case, command):
    bag_dir, target, _ = spoil(closed, tmp_path, case)
    with pytest.raises(RecordingError) as err:
        recording.info(bag_dir)
    extra = [str(tmp_path / a) if a == "OUT" else a for a in COMMANDS[command]]
    out = subprocess.run([str(BIN / "aeroharvest"), command, str(bag_dir.parent), *extra],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    assert out.stderr.splitlines() == [f"aeroharvest: error: {err.value}"]
    assert str(target) in out.stderr and out.stdout == ""


@pytest.mark.parametrize("case", SPOILED, ids=SPOILED_IDS)
def test_replay_refuses_the_recording_before_any_node_starts(closed, tmp_path, monkeypatch, capsys, case):
    import analysis.replay
    from analysis.cli import main

    bag_dir, target, _ = spoil(closed, tmp_path, case)
    started = []
    monkeypatch.setattr(analysis.replay, "NodeRuntime", lambda *a, **k: started.append(a))
    assert main(["replay", str(bag_dir), "--domain-id", "199"]) == 2
    assert started == []
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"aeroharvest: error: {target}")
