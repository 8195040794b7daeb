"""
Messages as serialized bytes: paths written and read, maps read, without an object per item.

rclpy builds a message object per ``PoseStamped`` and converts each one to C when it
publishes (about 12 us and 7 us a pose here), and a subscriber pays about 28 us a pose to
turn the bytes back into objects: most of a 300-pose path's round trip. Every pose of the
node's paths carries the path's header, so their serialized form repeats one block per pose
with only the numbers changing; :func:`path_bytes` writes that form in one numpy pass, for
``Publisher.publish``, which takes serialized bytes as they are (rclpy's ``publish_raw``), and
:func:`path_points` reads the points back from such bytes.

The form is the one every ROS 2 middleware of Jazzy uses for these types: CDR (OMG XCDR
version 1), little endian, a 4-byte encapsulation header, each primitive aligned to its size
counted from the end of that header, a string as its ``uint32`` length (the terminating NUL
included), its bytes and the NUL, a sequence as its ``uint32`` length and its elements.
:func:`wire_matches` checks the bytes against the middleware's own deserializer
(``rclpy.serialization.deserialize_message``): the publisher uses the bytes only when that
check holds, and falls back to message objects otherwise (see
:class:`~apf_dwa_planner.ros.outputs.Outputs`).

A map is the other large message: rclpy's deserializer holds the interpreter for about 50-90
ms on a 4,000 x 4,000 ``nav_msgs/OccupancyGrid`` (its 16 million cells), which stalls every
other thread of the node, the executor included. :func:`occupancy_grid` lets rclpy read
only the header and ``info`` and takes the cells as one array.
"""

from __future__ import annotations

import array
import struct
from typing import Optional, Tuple

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.conversions import path_orientations
from apf_dwa_planner.ros.conversions import path_to_msg
from apf_dwa_planner.ros.conversions import Stamp
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path
import numpy as np
import numpy.typing as npt
from rclpy.serialization import deserialize_message
from std_msgs.msg import Header

FloatArray = npt.NDArray[np.float64]

ENCAPSULATION = b'\x00\x01\x00\x00'
"""The encapsulation header of little-endian CDR (``CDR_LE``, no options)."""

POSE_DOUBLES = 7
"""The ``float64`` of a ``geometry_msgs/Pose``: position x, y, z, orientation x, y, z, w."""


def _pad(offset: int, alignment: int) -> bytes:
    """Return the zero bytes that align ``offset`` (counted after the encapsulation)."""
    return b'\x00' * (-offset % alignment)


def header_bytes(offset: int, stamp: Stamp, frame: bytes) -> bytes:
    """
    Serialize a ``std_msgs/Header`` that starts at ``offset`` (a multiple of 4).

    Parameters
    ----------
    offset : int
        Where it starts, counted after the encapsulation header.
    stamp : tuple of int
        ``(sec, nanosec)``.
    frame : bytes
        ``frame_id`` in UTF-8.

    Returns
    -------
    bytes
        ``int32 sec``, ``uint32 nanosec``, the string; no padding after it.

    """
    assert offset % 4 == 0
    return struct.pack('<iII', stamp[0], stamp[1], len(frame) + 1) + frame + b'\x00'


def _pose_head(offset: int, stamp: Stamp, frame: bytes) -> bytes:
    """Return a ``PoseStamped``'s header and the padding before its ``float64``."""
    head = header_bytes(offset, stamp, frame)
    return head + _pad(offset + len(head), 8)


def _prefix(stamp: Stamp, frame: bytes, count: int) -> bytes:
    """Return the encapsulation, the path's header and the length of ``poses``."""
    head = header_bytes(0, stamp, frame)
    head += _pad(len(head), 4)
    return ENCAPSULATION + head + struct.pack('<I', count)


def path_bytes(points: npt.ArrayLike, header: Header,
               final_orientation: Optional[Quaternion] = None) -> bytes:
    """
    Serialize the ``nav_msgs/Path`` that ``path_to_msg`` builds, without building it.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Points (x, y) in m; may be empty.
    header : std_msgs.msg.Header
        Frame and stamp of the path and of every pose.
    final_orientation : geometry_msgs.msg.Quaternion, optional
        Orientation of the last pose; by default it faces along the path.

    Returns
    -------
    bytes
        The message in CDR, for ``Publisher.publish``: deserialized, it equals
        ``path_to_msg(points, header, final_orientation)`` field by field.

    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    stamp = (int(header.stamp.sec), int(header.stamp.nanosec))
    frame = header.frame_id.encode('utf-8')
    n = len(points)
    prefix = _prefix(stamp, frame, n)
    if n == 0:
        return prefix
    values = np.zeros((n, POSE_DOUBLES), dtype='<f8')
    values[:, :2] = points
    values[:, 3:] = path_orientations(points, final_orientation)
    # The first pose starts where the prefix ends; every later one starts 8-aligned (the
    # one before ends with a float64), so they all have the same head.
    first = _pose_head(len(prefix) - len(ENCAPSULATION), stamp, frame)
    head = _pose_head(0, stamp, frame)
    block = np.empty((n - 1, len(head) + 8 * POSE_DOUBLES), dtype=np.uint8)
    block[:, :len(head)] = np.frombuffer(head, dtype=np.uint8)
    block[:, len(head):] = values[1:].view(np.uint8).reshape(n - 1, 8 * POSE_DOUBLES)
    return prefix + first + values[0].tobytes() + block.tobytes()


def _read_header(data: bytes, offset: int) -> Tuple[Stamp, bytes, int]:
    """Read a header at ``offset`` of the payload; return stamp, frame and the next offset."""
    start = len(ENCAPSULATION) + offset
    sec, nanosec, length = struct.unpack_from('<iII', data, start)
    if length < 1 or start + 12 + length > len(data):
        raise ValueError('truncated header')
    frame = data[start + 12:start + 11 + length]
    return (sec, nanosec), frame, offset + 12 + length


def path_points(data: bytes) -> Tuple[Stamp, str, FloatArray]:
    """
    Read the stamp, frame and points of a serialized ``nav_msgs/Path``.

    Bytes of the form :func:`path_bytes` writes (every pose with the path's header) are read
    with numpy; any other path (poses with headers of their own, big-endian CDR) is
    deserialized by rclpy instead, so every path is read right.

    Parameters
    ----------
    data : bytes
        The message as a raw subscription receives it.

    Returns
    -------
    stamp : tuple of int
        The path's ``header.stamp``.
    frame : str
        Its ``header.frame_id``.
    points : ndarray, shape (N, 2)
        ``(x, y)`` of every pose in m.

    """
    try:
        if data[:2] != ENCAPSULATION[:2]:
            raise ValueError('not little-endian CDR')
        stamp, frame, offset = _read_header(data, 0)
        offset += -offset % 4
        (n,) = struct.unpack_from('<I', data, len(ENCAPSULATION) + offset)
        offset += 4
        first = _pose_head(offset, stamp, frame)
        head = _pose_head(0, stamp, frame)
        row = len(head) + 8 * POSE_DOUBLES
        begin = len(ENCAPSULATION) + offset
        body = begin + len(first) + 8 * POSE_DOUBLES
        if n == 0:
            if len(data) - begin >= 4:         # not a path (or a bigger one cut short)
                raise ValueError('unexpected bytes')
            return stamp, frame.decode('utf-8'), np.zeros((0, 2))
        if len(data) - body not in range((n - 1) * row, (n - 1) * row + 4) \
                or data[begin:begin + len(first)] != first:
            raise ValueError('another layout')
        rows = np.frombuffer(data, dtype=np.uint8, count=(n - 1) * row, offset=body)
        rows = rows.reshape(n - 1, row)
        if not (rows[:, :len(head)] == np.frombuffer(head, dtype=np.uint8)).all():
            raise ValueError('poses with headers of their own')
        points = np.empty((n, 2))
        points[0] = np.frombuffer(data, dtype='<f8', count=2, offset=begin + len(first))
        points[1:] = rows[:, len(head):len(head) + 16].copy().view('<f8')
        return stamp, frame.decode('utf-8'), points
    except (ValueError, struct.error, UnicodeDecodeError):
        msg = deserialize_message(data, Path)
        return ((int(msg.header.stamp.sec), int(msg.header.stamp.nanosec)),
                msg.header.frame_id, path_from_msg(msg))


GRID_INFO_BYTES = 20
"""Bytes of ``nav_msgs/MapMetaData`` before its origin: ``map_load_time``, ``resolution``,
``width``, ``height``."""


def occupancy_grid(data: bytes) -> OccupancyGrid:
    """
    Deserialize a ``nav_msgs/OccupancyGrid``, its cells in one copy.

    rclpy deserializes the header and ``info`` (the bytes before ``data``, with an empty
    ``data``); the cells are copied into the message's ``array('b')`` at once. Bytes of any
    other layout (big-endian CDR, a length that does not fit) are deserialized by rclpy
    whole, so every message is read right.

    Parameters
    ----------
    data : bytes
        The message as a raw subscription receives it.

    Returns
    -------
    nav_msgs.msg.OccupancyGrid
        The message, equal to ``deserialize_message(data, OccupancyGrid)``.

    """
    try:
        if data[:2] != ENCAPSULATION[:2]:
            raise ValueError('not little-endian CDR')
        _, _, offset = _read_header(data, 0)
        offset += -offset % 4 + GRID_INFO_BYTES
        offset += -offset % 8 + 8 * POSE_DOUBLES
        at = len(ENCAPSULATION) + offset
        (count,) = struct.unpack_from('<I', data, at)
        if len(data) - (at + 4) not in range(count, count + 4):
            raise ValueError('another layout')
        head = deserialize_message(data[:at] + b'\x00\x00\x00\x00', OccupancyGrid)
    except (ValueError, struct.error):
        return deserialize_message(data, OccupancyGrid)
    cells = array.array('b')
    cells.frombytes(memoryview(data)[at + 4:at + 4 + count])
    head.data = cells
    return head


def wire_matches(frame_id: str) -> bool:
    """
    Whether the middleware reads :func:`path_bytes` as the message :func:`path_to_msg` builds.

    Deserializes sample paths in ``frame_id`` (empty, one pose, several with a repeated
    point and a final orientation) with rclpy and compares them with the message objects,
    field by field.

    Parameters
    ----------
    frame_id : str
        The frame the node publishes in.

    Returns
    -------
    bool
        ``False`` when any sample differs or cannot be deserialized.

    """
    header = Header(frame_id=frame_id)
    header.stamp.sec, header.stamp.nanosec = 1712, 500
    final = Quaternion(x=0.0, y=0.0, z=0.6, w=0.8)
    samples = [(np.zeros((0, 2)), None), (np.array([[1.5, -2.0]]), final),
               (np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.0], [0.2, 0.3]]), final),
               (np.array([[0.0, 0.0], [-1.0, 0.5], [2.0, 1.0]]), None)]
    try:
        return all(deserialize_message(path_bytes(points, header, q), Path)
                   == path_to_msg(points, header, q) for points, q in samples)
    except Exception:  # rclpy's deserializer raises its own error types
        return False
