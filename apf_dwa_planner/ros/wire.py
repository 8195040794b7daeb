"""
Messages as bytes: paths and statuses written and read, maps read, without an object per item.

rclpy builds a message object per ``PoseStamped`` and converts each one to C when it
publishes (about 12 us and 7 us a pose here), and a subscriber pays about 28 us a pose to
turn the bytes back into objects: most of a 300-pose path's round trip. Every pose of the
node's paths carries the path's header, so their serialized form repeats one block per pose
with only the numbers changing; :func:`path_bytes` writes that form in one numpy pass, for
``Publisher.publish``, which takes serialized bytes as they are (rclpy's ``publish_raw``), and
:func:`path_points` reads the points back from such bytes. A ``planning_status`` is one
``DiagnosticStatus`` of about 15 key/value strings: :func:`status_bytes` writes it and
:func:`status_fields` reads it, with :mod:`struct`.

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
from typing import List, NamedTuple, Optional, Sequence, Tuple

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.conversions import path_orientations
from apf_dwa_planner.ros.conversions import path_to_msg
from apf_dwa_planner.ros.conversions import Stamp
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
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

_PADS = (b'', b'\x00\x00\x00', b'\x00\x00', b'\x00')
"""The padding before a 4-aligned field, by the offset modulo 4."""

_UINT32 = struct.Struct('<I')
"""A ``uint32``, little endian (lengths of strings and sequences)."""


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


def _head_and_count(data: bytes) -> Tuple[Stamp, bytes, int, int]:
    """
    Read a little-endian message's header and the sequence length after it.

    Returns the stamp, the frame, the offset after the length (counted after the
    encapsulation header) and the length; raises ``ValueError`` for big-endian CDR.
    """
    if data[:2] != ENCAPSULATION[:2]:
        raise ValueError('not little-endian CDR')
    stamp, frame, offset = _read_header(data, 0)
    offset += -offset % 4
    (count,) = _UINT32.unpack_from(data, len(ENCAPSULATION) + offset)
    return stamp, frame, offset + 4, count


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
        stamp, frame, offset, n = _head_and_count(data)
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


class StatusFields(NamedTuple):
    """The fields of a ``planning_status`` message: one ``DiagnosticStatus`` in an array."""

    stamp: Stamp
    """The array's ``header.stamp``."""
    frame: str
    """Its ``header.frame_id``."""
    level: int
    """``DiagnosticStatus.level``."""
    name: str
    """``DiagnosticStatus.name``."""
    message: str
    """``DiagnosticStatus.message``."""
    hardware_id: str
    """``DiagnosticStatus.hardware_id``."""
    values: Tuple[Tuple[str, str], ...]
    """``DiagnosticStatus.values`` as (key, value) pairs, in order."""


def _strings_bytes(texts: Sequence[str], offset: int) -> Tuple[bytes, int]:
    """Serialize CDR strings one after another from ``offset``; return them and the end."""
    parts = []
    pack = _UINT32.pack
    for text in texts:
        data = text.encode('utf-8')
        parts.append(_PADS[offset & 3])
        offset += -offset % 4
        parts.append(pack(len(data) + 1))
        parts.append(data)
        parts.append(b'\x00')
        offset += 5 + len(data)
    return b''.join(parts), offset


def status_bytes(fields: StatusFields) -> bytes:
    """
    Serialize a ``diagnostic_msgs/DiagnosticArray`` holding one status, without building it.

    rclpy builds an object per ``KeyValue`` and converts each to C when it publishes (about
    30 and 47 us for a status of 15 keys, scratch measure), and a subscriber pays about 67 us
    to turn the bytes back into objects; this writes the bytes in one pass.

    Parameters
    ----------
    fields : StatusFields
        The header and the one status.

    Returns
    -------
    bytes
        The message in CDR, for ``Publisher.publish``: deserialized, it holds these fields.

    """
    head = header_bytes(0, fields.stamp, fields.frame.encode('utf-8'))
    head += _PADS[len(head) & 3] + _UINT32.pack(1) + bytes([fields.level])
    texts, end = _strings_bytes((fields.name, fields.message, fields.hardware_id), len(head))
    count = _PADS[end & 3] + _UINT32.pack(len(fields.values))
    values, _ = _strings_bytes([t for pair in fields.values for t in pair],
                               end + len(count))
    return b''.join((ENCAPSULATION, head, texts, count, values))


def status_message(fields: StatusFields) -> DiagnosticArray:
    """Build the ``DiagnosticArray`` that :func:`status_bytes` serializes (one status)."""
    header = Header(frame_id=fields.frame)
    header.stamp.sec, header.stamp.nanosec = fields.stamp
    status = DiagnosticStatus(level=bytes([fields.level]), name=fields.name,
                              message=fields.message, hardware_id=fields.hardware_id)
    status.values = [KeyValue(key=k, value=v) for k, v in fields.values]
    return DiagnosticArray(header=header, status=[status])


def _take_strings(data: bytes, offset: int, count: int) -> Tuple[List[str], int]:
    """Read ``count`` CDR strings from ``offset`` of the payload; return them and the end."""
    texts = []
    unpack = _UINT32.unpack_from
    start = len(ENCAPSULATION) + offset
    for _ in range(count):
        start += -start % 4                     # the 4-byte encapsulation keeps alignment
        (length,) = unpack(data, start)
        end = start + 4 + length
        if length < 1 or end > len(data) or data[end - 1] != 0:
            raise ValueError('truncated string')
        texts.append(data[start + 4:end - 1].decode('utf-8'))
        start = end
    return texts, start - len(ENCAPSULATION)


def status_fields(data: bytes) -> StatusFields:
    """
    Read the fields of a serialized ``planning_status`` (its first status).

    Little-endian CDR is read here; anything else (big-endian CDR, bytes that do not parse)
    is deserialized by rclpy instead, so every message is read right.

    Parameters
    ----------
    data : bytes
        The message as a raw subscription receives it.

    Returns
    -------
    StatusFields
        The header and the first status; an array without a status gives level 0, empty
        strings and no values.

    """
    try:
        stamp, frame, offset, count = _head_and_count(data)
        if count == 0:
            return StatusFields(stamp, frame.decode('utf-8'), 0, '', '', '', ())
        level = data[len(ENCAPSULATION) + offset]
        (name, message, hardware_id), offset = _take_strings(data, offset + 1, 3)
        offset += -offset % 4
        (n,) = _UINT32.unpack_from(data, len(ENCAPSULATION) + offset)
        texts, _ = _take_strings(data, offset + 4, 2 * n)
        values = list(zip(texts[0::2], texts[1::2]))
        return StatusFields(stamp, frame.decode('utf-8'), level, name, message, hardware_id,
                            tuple(values))
    except (ValueError, IndexError, struct.error, UnicodeDecodeError):
        msg = deserialize_message(data, DiagnosticArray)
        return status_fields_of(msg)


def status_fields_of(msg: DiagnosticArray) -> StatusFields:
    """Return the :class:`StatusFields` of a ``DiagnosticArray`` message (its first status)."""
    stamp = (int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
    if not msg.status:
        return StatusFields(stamp, msg.header.frame_id, 0, '', '', '', ())
    first = msg.status[0]
    # A byte field: rclpy gives bytes of length one.
    level = first.level[0] if isinstance(first.level, bytes) else int(first.level)
    return StatusFields(stamp, msg.header.frame_id, level, first.name, first.message,
                        first.hardware_id, tuple((kv.key, kv.value) for kv in first.values))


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
    Whether the middleware reads our bytes as the message objects they stand for.

    Deserializes sample paths in ``frame_id`` (empty, one pose, several with a repeated
    point and a final orientation) and sample statuses (no values, several, empty and
    non-ASCII strings, every length modulo 4) with rclpy and compares them with the message
    objects of :func:`path_to_msg` and :func:`status_message`, field by field.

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
    statuses = [StatusFields((1712, 500), frame_id, 0, 'apf_dwa_planner', '', '', ()),
                StatusFields((7, 8), frame_id, 2, 'n', 'a message: 1.5 m', 'hw',
                             (('result', 'TIMEOUT'), ('', 'x'), ('ab', ''), ('abc', 'abcd'),
                              ('r\u00e9sum\u00e9', '\u00b1 0.2 m')))]
    try:
        return all(deserialize_message(path_bytes(points, header, q), Path)
                   == path_to_msg(points, header, q) for points, q in samples) and all(
            deserialize_message(status_bytes(f), DiagnosticArray) == status_message(f)
            and status_fields(status_bytes(f)) == f for f in statuses)
    except Exception:  # rclpy's deserializer raises its own error types
        return False
