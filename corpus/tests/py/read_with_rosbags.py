"""Reads MCAP files as ROS 2 bags with Python rosbags' AnyReader (the ROS 2 Humble type store for standard
types; types it lacks, such as cdsp_msgs, come from the definitions in the file) and deserialises every
message. Prints, per file, the number of messages deserialised, the number the bag's summary declares,
the count per message type, and the first message of each cdsp_msgs type as a dict (NaN as null).

usage: read_with_rosbags.py FILE...
"""

import json
import math
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


def plain(v):
    if isinstance(v, float) and math.isnan(v):
        return None
    if hasattr(v, "tolist"):
        return v.tolist()
    return v


def fields(msg):
    return {k: plain(v) for k, v in vars(msg).items() if not k.isupper() and not k.startswith("_")}


def read(path):
    types, first = {}, {}
    deserialised = 0
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            deserialised += 1
            types[connection.msgtype] = types.get(connection.msgtype, 0) + 1
            if connection.msgtype.startswith("cdsp_msgs/"):
                first.setdefault(connection.msgtype, fields(msg))
        declared = reader.message_count
    return {"deserialised": deserialised, "declared": declared, "types": types, "first": first}


print(json.dumps({path: read(path) for path in sys.argv[1:]}))
