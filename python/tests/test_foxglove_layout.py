"""docs/foxglove/vemx.json, the layout Foxglove Studio imports for a vemx recording: every topic it names is a
channel of a real recording (read from the MCAP file's summary section, apart from vemx's own reader) with the
message type its panel shows, and its panels and its layout tree name each other."""
import json
import struct

from conftest import ROOT

LAYOUT = ROOT / "docs" / "foxglove" / "vemx.json"
MAGIC = b"\x89MCAP0\r\n"


def mcap_channels(data):
    """{topic: schema name} of an MCAP file's top-level Channel records (the summary repeats every channel)."""
    assert data[:8] == MAGIC and data[-8:] == MAGIC
    schemas, channels, at = {}, {}, 8

    def string(buf, i):
        (n,) = struct.unpack_from("<I", buf, i)
        return buf[i + 4:i + 4 + n].decode(), i + 4 + n

    while at < len(data) - 8:
        opcode, length = data[at], struct.unpack_from("<Q", data, at + 1)[0]
        content = data[at + 9:at + 9 + length]
        if opcode == 0x03:  # Schema: id, name, encoding, data
            (schema_id,) = struct.unpack_from("<H", content, 0)
            schemas[schema_id], _ = string(content, 2)
        elif opcode == 0x04:  # Channel: id, schema_id, topic, message_encoding, metadata
            _, schema_id = struct.unpack_from("<HH", content, 0)
            topic, _ = string(content, 4)
            channels[topic] = schema_id
        at += 9 + length
    return {topic: schemas[schema_id] for topic, schema_id in channels.items()}


def panels_in(tree):
    return [tree] if isinstance(tree, str) else panels_in(tree["first"]) + panels_in(tree["second"])


def test_every_topic_the_layout_names_is_a_recorded_topic_of_its_panels_type(client, finished_trial, tmp_path):
    layout = json.loads(LAYOUT.read_text())
    config = layout["configById"]
    assert sorted(panels_in(layout["layout"])) == sorted(config)
    wanted = {}  # topic -> the type its panel draws
    for panel, settings in config.items():
        kind = panel.split("!")[0]
        if kind == "3D":
            for topic in settings["topics"]:
                wanted[topic] = None
            assert settings["followTf"] == "odom"  # the frame every recording has (map -> odom with SLAM)
        elif kind == "Image":
            wanted[settings["imageMode"]["imageTopic"]] = "sensor_msgs/msg/Image"
        elif kind in ("Plot", "StateTransitions"):
            for path in settings["paths"]:
                topic, field = path["value"].split(".", 1)
                assert field == "data"
                wanted[topic] = "std_msgs/msg/Float32" if kind == "Plot" else "std_msgs/msg/String"
        elif kind == "RawMessages":
            wanted[settings["topicPath"]] = "std_msgs/msg/String"
    assert {"/map", "/vemx/path", "/vemx/frontiers", "/vemx/goal", "/camera/image_raw", "/vemx/ssim", "/vemx/rooms"} <= set(wanted)
    files = client.download_report(finished_trial[0], tmp_path, files=False, recording=True)
    recorded = mcap_channels(files.paths["recording.mcap"].read_bytes())
    for topic, schema in wanted.items():
        assert topic in recorded, f"{topic}: not a topic of a recording ({sorted(recorded)})"
        assert schema is None or recorded[topic] == schema, f"{topic}: {recorded[topic]}, not {schema}"
    three_d = {"/map": "nav_msgs/msg/OccupancyGrid", "/vemx/path": "nav_msgs/msg/Path", "/vemx/frontiers": "visualization_msgs/msg/MarkerArray",
               "/vemx/goal": "geometry_msgs/msg/PoseStamped", "/scan": "sensor_msgs/msg/LaserScan"}
    assert {t: recorded[t] for t in three_d} == three_d
    assert "/tf" in recorded and "/tf_static" in recorded  # the robot's frames, which the 3D panel follows
