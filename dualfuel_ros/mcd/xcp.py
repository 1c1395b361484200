"""An XCP slave (ASAM MCD-1 XCP 1.4, XCP on Ethernet: TCP and UDP) serving the ECU's memory map.

No ROS here. :class:`XcpSlave` is the protocol: it answers command packets from the memory
image of :class:`dualfuel_ros.mcd.a2l.EcuMap` (measurements the graph updates with
:meth:`XcpSlave.set_measurement`, characteristics a master may write), and turns an event
(:meth:`XcpSlave.event`: one per engine cycle, one per firing with several cylinders) into the
DAQ packets of the DAQ lists the master configured. :class:`XcpTcpServer` carries it on TCP and
on UDP at the same port number (each message ``LEN CTR packet``, LEN and CTR 16-bit Intel, ASAM
XCP on Ethernet 1.4), one master at a time: while one is connected another TCP connection is
accepted and closed at once, and another UDP master's datagrams are ignored.

Supported: CONNECT (Intel byte order, byte address granularity, MAX_CTO
:data:`~dualfuel_ros.mcd.a2l.MAX_CTO`), DISCONNECT, GET_STATUS, SYNCH, GET_COMM_MODE_INFO (master
block mode), GET_ID (type 0 ASCII text, 1 the A2L name, 2 the A2L path, 4 the A2L file itself;
the text is uploaded from the MTA), SET_MTA, UPLOAD, SHORT_UPLOAD, DOWNLOAD, DOWNLOAD_NEXT;
dynamic DAQ: GET_DAQ_PROCESSOR_INFO, GET_DAQ_RESOLUTION_INFO, GET_DAQ_EVENT_INFO, FREE_DAQ,
ALLOC_DAQ, ALLOC_ODT, ALLOC_ODT_ENTRY, SET_DAQ_PTR, WRITE_DAQ, SET_DAQ_LIST_MODE,
GET_DAQ_LIST_MODE, START_STOP_DAQ_LIST, START_STOP_SYNCH, GET_DAQ_CLOCK; absolute ODT numbers
as PIDs, prescalers, 4-byte timestamps in µs of simulated time.

Errors are the standard codes (:data:`ERRORS`): an unknown command ERR_CMD_UNKNOWN, a short
packet ERR_CMD_SYNTAX, a bad parameter ERR_OUT_OF_RANGE, a read or write outside the mapped
memory or a write outside a characteristic ERR_ACCESS_DENIED, a write to the read-only segment
(EPK, identification strings) or to a read-only characteristic ERR_WRITE_PROTECTED, a value
outside the characteristic's limits ERR_OUT_OF_RANGE. A bad packet is answered (or, before
CONNECT, ignored); it never stops the slave.
"""

from __future__ import annotations

import math
import selectors
import socket
import struct
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

from dualfuel_ros.control.characteristics import validate
from dualfuel_ros.mcd import a2l

ERRORS = {
    "ERR_CMD_SYNCH": 0x00, "ERR_CMD_BUSY": 0x10, "ERR_DAQ_ACTIVE": 0x11,
    "ERR_CMD_UNKNOWN": 0x20, "ERR_CMD_SYNTAX": 0x21, "ERR_OUT_OF_RANGE": 0x22,
    "ERR_WRITE_PROTECTED": 0x23, "ERR_ACCESS_DENIED": 0x24, "ERR_MODE_NOT_VALID": 0x27,
    "ERR_SEQUENCE": 0x29, "ERR_DAQ_CONFIG": 0x2A, "ERR_MEMORY_OVERFLOW": 0x30,
}
"""XCP error codes (ASAM XCP 1.4 Part 2, §1.6.2) the slave sends."""

CMD = {
    "CONNECT": 0xFF, "DISCONNECT": 0xFE, "GET_STATUS": 0xFD, "SYNCH": 0xFC,
    "GET_COMM_MODE_INFO": 0xFB, "GET_ID": 0xFA, "SET_MTA": 0xF6, "UPLOAD": 0xF5,
    "SHORT_UPLOAD": 0xF4, "DOWNLOAD": 0xF0, "DOWNLOAD_NEXT": 0xEF,
    "SET_DAQ_PTR": 0xE2, "WRITE_DAQ": 0xE1, "SET_DAQ_LIST_MODE": 0xE0, "GET_DAQ_LIST_MODE": 0xDF,
    "START_STOP_DAQ_LIST": 0xDE, "START_STOP_SYNCH": 0xDD, "GET_DAQ_CLOCK": 0xDC,
    "GET_DAQ_PROCESSOR_INFO": 0xDA, "GET_DAQ_RESOLUTION_INFO": 0xD9, "GET_DAQ_EVENT_INFO": 0xD7,
    "FREE_DAQ": 0xD6, "ALLOC_DAQ": 0xD5, "ALLOC_ODT": 0xD4, "ALLOC_ODT_ENTRY": 0xD3,
}
"""Command codes (PIDs) the slave implements."""

ID_BASE = 0x01000000
"""Where GET_ID puts the requested identification for the master to upload."""

MAX_BS = 255
"""Largest block of a master block-mode DOWNLOAD, in packets."""
MAX_PID = 0xFB
"""Largest DAQ packet identifier (absolute ODT number)."""
MAX_ENTRIES = 4096
"""ODT entries the slave keeps over all DAQ lists."""
TIMESTAMP_SIZE = 4
"""Bytes of a DAQ timestamp (µs of simulated time, modulo 2**32)."""


class XcpError(Exception):
    """A command refused with an XCP error code (and optional extra bytes of the response)."""

    def __init__(self, name: str, extra: bytes = b""):
        super().__init__(name)
        self.code = ERRORS[name]
        self.extra = extra


@dataclass
class DaqList:
    """A dynamic DAQ list: its ODTs (each a list of ``[address, size]`` entries) and mode."""

    odts: list = field(default_factory=list)
    event: int | None = None
    prescaler: int = 1
    priority: int = 0
    timestamp: bool = False
    selected: bool = False
    running: bool = False
    first_pid: int = 0
    count: int = 0


class XcpSlave:
    """The XCP protocol engine on the memory image of ``ecu`` (see the module docstring).

    Parameters
    ----------
    ecu : dualfuel_ros.mcd.a2l.EcuMap
        The memory map (measurements, characteristics, event channels).
    a2l_name : str
        The A2L's name without path and extension (GET_ID type 1).
    a2l_path : str
        The A2L file (GET_ID type 2; its content is GET_ID type 4).
    on_write : callable, optional
        ``on_write(name, value)`` after a master's DOWNLOAD changed a characteristic (checked
        against its limits already); the graph publishes it as a calibration event.

    All methods are thread-safe (one lock): the graph calls :meth:`set_measurement` and
    :meth:`event` while the server thread calls :meth:`handle`.
    """

    def __init__(self, ecu: a2l.EcuMap, a2l_name: str = "ecu", a2l_path: str = "",
                 on_write: Callable[[str, float], None] | None = None):
        self.ecu = ecu
        self.lock = threading.RLock()
        self.a2l_name = a2l_name
        self.a2l_path = a2l_path
        self.on_write = on_write
        top = max(m.address for m in ecu.measurements) + 8
        self.measurements = bytearray(struct.pack("<d", math.nan) * ((top - a2l.MEASUREMENT_BASE)
                                                                     // 8))
        self.characteristics = bytearray(b"".join(struct.pack("<d", c.spec.default)
                                                  for c in ecu.characteristics))
        info = a2l.EPK.encode() + b"\0"
        self.event_names = {}
        for number, name in ecu.events:
            self.event_names[number] = (a2l.INFO_BASE + len(info), name.encode())
            info += name.encode() + b"\0"
        self.info = bytearray(info.ljust(a2l.INFO_SIZE, b"\0"))
        self.id_data = bytearray()
        self._addr = {m.name: m.address for m in ecu.measurements}
        self._char_index = {c.name: i for i, c in enumerate(ecu.characteristics)}
        self.connected = False
        self.mta = 0
        self.block: tuple[int, bytearray, int] | None = None  # (address, data, remaining)
        self.daq: list[DaqList] = []
        self.daq_phase = 0  # 0 freed, 1 DAQ lists, 2 ODTs, 3 entries allocated
        self.daq_ptr: tuple[int, int, int] | None = None
        self.time_us = 0
        self.writes = 0
        self.refused = 0

    # -- the memory image --------------------------------------------------------------------

    def _region(self, address: int, size: int):
        """Return ``(kind, buffer, offset)`` of the mapped region holding the whole range."""
        for kind, base, buf in (("meas", a2l.MEASUREMENT_BASE, self.measurements),
                                ("char", a2l.CHARACTERISTIC_BASE, self.characteristics),
                                ("info", a2l.INFO_BASE, self.info),
                                ("id", ID_BASE, self.id_data)):
            if base <= address and address + size <= base + len(buf):
                return kind, buf, address - base
        raise XcpError("ERR_ACCESS_DENIED")

    def read(self, address: int, size: int) -> bytes:
        """Return ``size`` bytes at ``address`` (XcpError ERR_ACCESS_DENIED if not mapped)."""
        with self.lock:
            _, buf, off = self._region(address, size)
            return bytes(buf[off:off + size])

    def write(self, address: int, data: bytes) -> list[tuple[str, float]]:
        """Write ``data`` at ``address`` as a master's DOWNLOAD does; return what changed.

        The range must lie inside the characteristics (ERR_ACCESS_DENIED otherwise, or
        ERR_WRITE_PROTECTED in the read-only segment); every characteristic it touches must be
        writable (ERR_WRITE_PROTECTED) and end up within its limits (ERR_OUT_OF_RANGE, nothing
        written). Each changed characteristic is passed to ``on_write``.
        """
        with self.lock:
            try:
                kind, buf, off = self._region(address, len(data))
            except XcpError:
                kind = None
            if kind in ("info", "id"):
                raise XcpError("ERR_WRITE_PROTECTED")
            if kind != "char":
                raise XcpError("ERR_ACCESS_DENIED")
            if not data:
                return []
            new = bytearray(buf)
            new[off:off + len(data)] = data
            changed = []
            for i in range(off // 8, (off + len(data) - 1) // 8 + 1):
                entry = self.ecu.characteristics[i]
                if not entry.spec.writable:
                    raise XcpError("ERR_WRITE_PROTECTED")
                (value,) = struct.unpack_from("<d", new, 8 * i)
                try:
                    value = validate(entry.name, value)
                except ValueError:
                    raise XcpError("ERR_OUT_OF_RANGE") from None
                changed.append((entry.name, value))
            buf[:] = new
            self.writes += 1
        for name, value in changed:
            if self.on_write is not None:
                self.on_write(name, value)
        return changed

    def set_measurement(self, name: str, value: float) -> None:
        """Store the latest value of measurement ``name`` (an A2L MEASUREMENT name)."""
        addr = self._addr.get(name)
        if addr is None:
            return
        with self.lock:
            struct.pack_into("<d", self.measurements, addr - a2l.MEASUREMENT_BASE, float(value))

    def set_characteristic(self, name: str, value: float) -> None:
        """Mirror a characteristic's value written by another tool (a calibration event)."""
        i = self._char_index.get(name)
        if i is None:
            return
        with self.lock:
            struct.pack_into("<d", self.characteristics, 8 * i, float(value))

    def characteristic(self, name: str) -> float:
        """Return the value of characteristic ``name`` in the slave's memory."""
        with self.lock:
            return struct.unpack_from("<d", self.characteristics, 8 * self._char_index[name])[0]

    def measurement(self, name: str) -> float:
        """Return the latest value of measurement ``name``."""
        with self.lock:
            return struct.unpack_from("<d", self.measurements,
                                      self._addr[name] - a2l.MEASUREMENT_BASE)[0]

    # -- DAQ events ----------------------------------------------------------------------------

    def event(self, channel: int, time_us: int) -> list[bytes]:
        """Sample the running DAQ lists of event ``channel``; return their DAQ packets.

        ``time_us`` is the event's simulated time in µs (the DAQ timestamp, modulo 2**32).
        """
        out = []
        with self.lock:
            self.time_us = int(time_us)
            if not self.connected:
                return out
            for daq in self.daq:
                if not daq.running or daq.event != channel:
                    continue
                daq.count += 1
                if (daq.count - 1) % daq.prescaler:
                    continue
                for j, odt in enumerate(daq.odts):
                    pkt = bytearray([daq.first_pid + j])
                    if j == 0 and daq.timestamp:
                        pkt += struct.pack("<I", self.time_us & 0xFFFFFFFF)
                    for address, size in odt:
                        if size:
                            _, buf, off = self._region(address, size)
                            pkt += buf[off:off + size]
                    out.append(bytes(pkt))
        return out

    def reset(self) -> None:
        """Disconnect and stop every DAQ list (the master went away)."""
        with self.lock:
            self.connected = False
            self.block = None
            for daq in self.daq:
                daq.running = daq.selected = False

    @property
    def daq_running(self) -> bool:
        """Whether a DAQ list is running."""
        return any(d.running for d in self.daq)

    # -- commands ------------------------------------------------------------------------------

    def handle(self, packet: bytes) -> bytes | None:
        """Answer one command packet; return the response packet (None: no response).

        Never raises: a packet the slave cannot use is answered with an error packet
        (``0xFE code``), or ignored before CONNECT, as the standard requires.
        """
        if not packet:
            return None
        with self.lock:
            pid = packet[0]
            if not self.connected and pid != CMD["CONNECT"]:
                return None
            if self.block is not None and pid != CMD["DOWNLOAD_NEXT"]:
                self.block = None  # an interrupted block transfer is dropped
            try:
                method = self._handlers().get(pid)
                if method is None:
                    raise XcpError("ERR_CMD_UNKNOWN")
                return method(packet)
            except XcpError as err:
                self.refused += 1
                return bytes([0xFE, err.code]) + err.extra
            except (struct.error, IndexError):
                self.refused += 1
                return bytes([0xFE, ERRORS["ERR_CMD_SYNTAX"]])

    def _handlers(self) -> dict:
        c = CMD
        return {c["CONNECT"]: self._connect, c["DISCONNECT"]: self._disconnect,
                c["GET_STATUS"]: self._get_status, c["SYNCH"]: self._synch,
                c["GET_COMM_MODE_INFO"]: self._comm_mode_info, c["GET_ID"]: self._get_id,
                c["SET_MTA"]: self._set_mta, c["UPLOAD"]: self._upload,
                c["SHORT_UPLOAD"]: self._short_upload, c["DOWNLOAD"]: self._download,
                c["DOWNLOAD_NEXT"]: self._download_next,
                c["GET_DAQ_PROCESSOR_INFO"]: self._daq_processor_info,
                c["GET_DAQ_RESOLUTION_INFO"]: self._daq_resolution_info,
                c["GET_DAQ_EVENT_INFO"]: self._daq_event_info, c["FREE_DAQ"]: self._free_daq,
                c["ALLOC_DAQ"]: self._alloc_daq, c["ALLOC_ODT"]: self._alloc_odt,
                c["ALLOC_ODT_ENTRY"]: self._alloc_odt_entry, c["SET_DAQ_PTR"]: self._set_daq_ptr,
                c["WRITE_DAQ"]: self._write_daq, c["SET_DAQ_LIST_MODE"]: self._set_daq_list_mode,
                c["GET_DAQ_LIST_MODE"]: self._get_daq_list_mode,
                c["START_STOP_DAQ_LIST"]: self._start_stop_daq_list,
                c["START_STOP_SYNCH"]: self._start_stop_synch,
                c["GET_DAQ_CLOCK"]: self._get_daq_clock}

    @staticmethod
    def _need(packet: bytes, n: int) -> None:
        if len(packet) < n:
            raise XcpError("ERR_CMD_SYNTAX")

    def _connect(self, packet):
        self._need(packet, 2)
        if packet[1] > 1:
            raise XcpError("ERR_OUT_OF_RANGE")
        self.connected = True
        resource = 0x01 | 0x04  # CAL/PAG (calibration), DAQ
        comm_basic = 0x80  # OPTIONAL (GET_COMM_MODE_INFO); Intel, BYTE granularity
        return struct.pack("<BBBBHBB", 0xFF, resource, comm_basic, a2l.MAX_CTO, a2l.MAX_DTO,
                           0x01, 0x01)

    def _disconnect(self, packet):
        self.reset()
        return b"\xff"

    def _get_status(self, packet):
        status = 0x40 if self.daq_running else 0x00
        return struct.pack("<BBBBH", 0xFF, status, 0x00, 0x00, 0)

    def _synch(self, packet):
        raise XcpError("ERR_CMD_SYNCH")

    def _comm_mode_info(self, packet):
        return bytes([0xFF, 0x00, 0x01, 0x00, MAX_BS, 0x00, 0x00, 0x10])

    def _get_id(self, packet):
        self._need(packet, 2)
        kind = packet[1]
        if kind == 0:
            text = f"dualfuel_ros ECU ({self.ecu.cylinders} cylinder(s))".encode()
        elif kind == 1:
            text = self.a2l_name.encode()
        elif kind == 2:
            text = (self.a2l_path or f"{self.a2l_name}.a2l").encode()
        elif kind == 4 and self.a2l_path:
            try:
                with open(self.a2l_path, "rb") as f:
                    text = f.read()
            except OSError:
                text = b""
        else:
            text = b""
        self.id_data = bytearray(text)
        self.mta = ID_BASE
        return struct.pack("<BBHI", 0xFF, 0x00, 0, len(text))

    def _set_mta(self, packet):
        self._need(packet, 8)
        if packet[3] != 0:
            raise XcpError("ERR_OUT_OF_RANGE")
        self.mta = struct.unpack_from("<I", packet, 4)[0]
        return b"\xff"

    def _upload_at(self, address, n):
        if not 1 <= n <= a2l.MAX_CTO - 1:
            raise XcpError("ERR_OUT_OF_RANGE")
        data = self.read(address, n)
        self.mta = address + n
        return b"\xff" + data

    def _upload(self, packet):
        self._need(packet, 2)
        return self._upload_at(self.mta, packet[1])

    def _short_upload(self, packet):
        self._need(packet, 8)
        if packet[3] != 0:
            raise XcpError("ERR_OUT_OF_RANGE")
        return self._upload_at(struct.unpack_from("<I", packet, 4)[0], packet[1])

    def _download(self, packet):
        self._need(packet, 2)
        n = packet[1]
        if n == 0:
            raise XcpError("ERR_OUT_OF_RANGE")
        data = packet[2:2 + n]
        if len(data) < n:  # the first packet of a master block transfer
            if n <= a2l.MAX_CTO - 2 or len(data) == 0 or n > MAX_BS * (a2l.MAX_CTO - 2):
                raise XcpError("ERR_CMD_SYNTAX")
            self.block = (self.mta, bytearray(data), n - len(data))
            return None
        self.write(self.mta, data)
        self.mta += n
        return b"\xff"

    def _download_next(self, packet):
        self._need(packet, 2)
        if self.block is None:
            raise XcpError("ERR_SEQUENCE")
        address, data, remaining = self.block
        if packet[1] != remaining:
            self.block = None
            raise XcpError("ERR_SEQUENCE", bytes([remaining & 0xFF]))
        chunk = packet[2:2 + remaining]
        if not chunk:
            self.block = None
            raise XcpError("ERR_CMD_SYNTAX")
        data += chunk
        remaining -= len(chunk)
        if remaining:
            self.block = (address, data, remaining)
            return None
        self.block = None
        self.write(address, bytes(data))
        self.mta = address + len(data)
        return b"\xff"

    # -- DAQ commands --------------------------------------------------------------------------

    def _daq_processor_info(self, packet):
        properties = 0x01 | 0x02 | 0x10  # dynamic, prescaler, timestamps
        return struct.pack("<BBHHBB", 0xFF, properties, a2l.MAX_DAQ, len(self.ecu.events), 0,
                           0x00)

    def _daq_resolution_info(self, packet):
        mode = TIMESTAMP_SIZE | (3 << 4)  # 4 bytes, unit 1 us, not fixed
        return struct.pack("<BBBBBBH", 0xFF, 1, a2l.MAX_ODT_ENTRY_SIZE, 1, 0, mode, 1)

    def _daq_event_info(self, packet):
        self._need(packet, 4)
        number = struct.unpack_from("<H", packet, 2)[0]
        if number not in self.event_names:
            raise XcpError("ERR_OUT_OF_RANGE")
        address, name = self.event_names[number]
        self.mta = address
        return bytes([0xFF, 0x04, 0xFF, len(name), 0, 0, 0])

    def _check_idle(self):
        if self.daq_running:
            raise XcpError("ERR_DAQ_ACTIVE")

    def _free_daq(self, packet):
        self.daq = []
        self.daq_phase = 0
        self.daq_ptr = None
        return b"\xff"

    def _alloc_daq(self, packet):
        self._need(packet, 4)
        if self.daq_phase != 0:
            raise XcpError("ERR_SEQUENCE")
        count = struct.unpack_from("<H", packet, 2)[0]
        if count > a2l.MAX_DAQ:
            raise XcpError("ERR_MEMORY_OVERFLOW")
        self.daq = [DaqList() for _ in range(count)]
        self.daq_phase = 1
        return b"\xff"

    def _daq_list(self, packet, at=2) -> tuple[int, DaqList]:
        number = struct.unpack_from("<H", packet, at)[0]
        if number >= len(self.daq):
            raise XcpError("ERR_OUT_OF_RANGE")
        return number, self.daq[number]

    def _alloc_odt(self, packet):
        self._need(packet, 5)
        if self.daq_phase not in (1, 2):
            raise XcpError("ERR_SEQUENCE")
        number, daq = self._daq_list(packet)
        count = packet[4]
        others = sum(len(d.odts) for i, d in enumerate(self.daq) if i != number)
        if others + count > MAX_PID + 1:
            raise XcpError("ERR_MEMORY_OVERFLOW")
        daq.odts = [[] for _ in range(count)]
        pid = 0
        for d in self.daq:
            d.first_pid = pid
            pid += len(d.odts)
        self.daq_phase = 2
        return b"\xff"

    def _alloc_odt_entry(self, packet):
        self._need(packet, 6)
        if self.daq_phase not in (2, 3):
            raise XcpError("ERR_SEQUENCE")
        _, daq = self._daq_list(packet)
        odt, count = packet[4], packet[5]
        if odt >= len(daq.odts):
            raise XcpError("ERR_OUT_OF_RANGE")
        total = sum(len(o) for d in self.daq for o in d.odts) - len(daq.odts[odt])
        if total + count > MAX_ENTRIES:
            raise XcpError("ERR_MEMORY_OVERFLOW")
        daq.odts[odt] = [[0, 0] for _ in range(count)]
        self.daq_phase = 3
        return b"\xff"

    def _set_daq_ptr(self, packet):
        self._need(packet, 6)
        number, daq = self._daq_list(packet)
        odt, entry = packet[4], packet[5]
        if odt >= len(daq.odts) or entry >= len(daq.odts[odt]):
            raise XcpError("ERR_OUT_OF_RANGE")
        if daq.running:
            raise XcpError("ERR_DAQ_ACTIVE")
        self.daq_ptr = (number, odt, entry)
        return b"\xff"

    def _write_daq(self, packet):
        self._need(packet, 8)
        if self.daq_ptr is None:
            raise XcpError("ERR_SEQUENCE")
        number, odt, entry = self.daq_ptr
        daq = self.daq[number]
        if entry >= len(daq.odts[odt]):
            raise XcpError("ERR_OUT_OF_RANGE")
        bit, size, ext = packet[1], packet[2], packet[3]
        address = struct.unpack_from("<I", packet, 4)[0]
        if bit != 0xFF or ext != 0 or not 1 <= size <= a2l.MAX_ODT_ENTRY_SIZE:
            raise XcpError("ERR_OUT_OF_RANGE")
        self._region(address, size)  # ERR_ACCESS_DENIED if not readable
        old = daq.odts[odt][entry]
        daq.odts[odt][entry] = [address, size]
        payload = sum(s for _, s in daq.odts[odt]) + 1 + (TIMESTAMP_SIZE if odt == 0 else 0)
        if payload > a2l.MAX_DTO:
            daq.odts[odt][entry] = old
            raise XcpError("ERR_DAQ_CONFIG")
        self.daq_ptr = (number, odt, entry + 1)
        return b"\xff"

    def _set_daq_list_mode(self, packet):
        self._need(packet, 8)
        mode = packet[1]
        _, daq = self._daq_list(packet)
        event = struct.unpack_from("<H", packet, 4)[0]
        prescaler, priority = packet[6], packet[7]
        if mode & ~0x10 & 0xFF:  # STIM, PID_OFF, alternating: not supported
            raise XcpError("ERR_MODE_NOT_VALID")
        if event not in self.event_names or prescaler < 1:
            raise XcpError("ERR_OUT_OF_RANGE")
        if daq.running:
            raise XcpError("ERR_DAQ_ACTIVE")
        daq.event, daq.prescaler, daq.priority = event, prescaler, priority
        daq.timestamp = bool(mode & 0x10)
        return b"\xff"

    def _get_daq_list_mode(self, packet):
        self._need(packet, 4)
        _, daq = self._daq_list(packet)
        mode = (0x01 if daq.selected else 0) | (0x10 if daq.timestamp else 0) | \
            (0x40 if daq.running else 0)
        return struct.pack("<BBHHBB", 0xFF, mode, 0, 0xFFFF if daq.event is None else daq.event,
                           daq.prescaler, daq.priority)

    def _start_stop_daq_list(self, packet):
        self._need(packet, 4)
        mode = packet[1]
        _, daq = self._daq_list(packet)
        if mode > 2:
            raise XcpError("ERR_OUT_OF_RANGE")
        if mode and (daq.event is None or not daq.odts):
            raise XcpError("ERR_DAQ_CONFIG")
        if mode == 0:
            daq.running = daq.selected = False
        elif mode == 1:
            daq.running, daq.count, daq.selected = True, 0, False
        else:
            daq.selected = True
        return bytes([0xFF, daq.first_pid])

    def _start_stop_synch(self, packet):
        self._need(packet, 2)
        mode = packet[1]
        if mode > 2:
            raise XcpError("ERR_OUT_OF_RANGE")
        for daq in self.daq:
            if mode == 0:
                daq.running = False
            elif daq.selected and mode == 1:
                daq.running, daq.count = True, 0
            elif daq.selected:
                daq.running = False
            daq.selected = False
        return b"\xff"

    def _get_daq_clock(self, packet):
        return struct.pack("<BBBBI", 0xFF, 0, 0, 0, self.time_us & 0xFFFFFFFF)


HEADER = struct.Struct("<HH")
"""XCP on Ethernet message header: LEN (bytes of the packet) and CTR, both Intel WORDs."""

MAX_PENDING = 4 * 1024 * 1024
"""Bytes of DAQ packets kept for a slow master; further ones are dropped (counted)."""


UDP_IDLE = 60.0
"""Seconds without a command after which a UDP master (which has no connection to lose) is
let go, so that a master that vanished does not lock the slave for the rest of the run."""


class XcpTcpServer:
    """Carry :class:`XcpSlave` on TCP (and UDP): one master at a time, a background thread.

    ``port`` 0 binds a free port (:attr:`port` tells which). With ``udp`` the slave also
    listens on the same UDP port (ASAM XCP on UDP/IP: each datagram one or more ``LEN CTR
    packet`` messages); the first master to CONNECT, on either transport, is served and the
    others refused until it disconnects (a UDP master also after :data:`UDP_IDLE` s of silence).
    ``log(level, text)`` reports connections and refusals (level ``"info"`` or ``"warn"``).
    """

    def __init__(self, slave: XcpSlave, host: str = "127.0.0.1", port: int = 5555,
                 log: Callable[[str, str], None] | None = None, udp: bool = True):
        self.slave = slave
        self.log = log or (lambda level, text: None)
        self.listener = socket.create_server((host, port))
        self.listener.setblocking(False)
        self.host, self.port = self.listener.getsockname()[:2]
        self.udp: socket.socket | None = None
        self.udp_peer = None
        self.udp_ctr = 0
        self.udp_heard = 0.0
        if udp:
            try:
                self.udp = socket.socket(socket.AF_INET6 if ":" in self.host else socket.AF_INET,
                                         socket.SOCK_DGRAM)
                self.udp.bind((self.host, self.port))
                self.udp.setblocking(False)
            except OSError as exc:
                self.log("warn", f"XCP: no UDP on {self.host}:{self.port} ({exc}); TCP only")
                self.udp = None
        self.selector = selectors.DefaultSelector()
        self.wake_r, self.wake_w = socket.socketpair()
        self.wake_r.setblocking(False)
        self.wake_w.setblocking(False)
        self.client: socket.socket | None = None
        self.peer = None
        self.inbuf = bytearray()
        self.outbuf = bytearray()
        self.pending = deque()
        self.out_lock = threading.Lock()
        self.ctr = 0
        self.dropped = 0
        self.refused_masters = 0
        self.closed = threading.Event()
        self.selector.register(self.listener, selectors.EVENT_READ, "accept")
        self.selector.register(self.wake_r, selectors.EVENT_READ, "wake")
        if self.udp is not None:
            self.selector.register(self.udp, selectors.EVENT_READ, "udp")
        self.thread = threading.Thread(target=self._serve, name="xcp-tcp", daemon=True)
        self.thread.start()

    def event(self, channel: int, time_us: int) -> None:
        """Send the DAQ packets of event ``channel`` (from any thread; never blocks)."""
        packets = self.slave.event(channel, time_us)
        if not packets:
            return
        with self.out_lock:
            size = sum(len(p) for p in self.pending)
            for p in packets:
                if size > MAX_PENDING:
                    self.dropped += 1
                    continue
                self.pending.append(p)
                size += len(p)
        try:
            self.wake_w.send(b"\0")
        except (BlockingIOError, OSError):
            pass

    def close(self) -> None:
        """Stop the thread, close the master's connection and the listening socket."""
        self.closed.set()
        try:
            self.wake_w.send(b"\0")
        except OSError:
            pass
        self.thread.join(timeout=5.0)
        for s in (self.client, self.listener, self.wake_r, self.wake_w, self.udp):
            if s is not None:
                try:
                    s.close()
                except OSError:
                    pass
        self.selector.close()

    def _frame(self, packet: bytes) -> bytes:
        frame = HEADER.pack(len(packet), self.ctr) + packet
        self.ctr = (self.ctr + 1) & 0xFFFF
        return frame

    def _serve(self) -> None:
        while not self.closed.is_set():
            try:
                ready = self.selector.select(timeout=0.5)
            except OSError:
                return
            for key, mask in ready:
                try:
                    if key.data == "accept":
                        self._accept()
                    elif key.data == "wake":
                        try:
                            while self.wake_r.recv(4096):
                                pass
                        except BlockingIOError:
                            pass
                    elif key.data == "udp":
                        self._receive_udp()
                    elif key.data == "client":
                        if mask & selectors.EVENT_READ:
                            self._receive()
                        if self.client is not None and mask & selectors.EVENT_WRITE:
                            self._flush()
                except OSError as exc:
                    self.log("warn", f"XCP connection error: {exc}")
                    self._drop_client()
            self._queue_daq()
            if self.udp_peer is not None and (not self.slave.connected or
                                              time.monotonic() - self.udp_heard > UDP_IDLE):
                self._drop_udp()

    def _drop_udp(self) -> None:
        self.log("info", f"XCP: UDP master {self.udp_peer[0]}:{self.udp_peer[1]} went away")
        self.udp_peer = None
        self.slave.reset()

    def _receive_udp(self) -> None:
        try:
            data, peer = self.udp.recvfrom(65536)
        except (BlockingIOError, OSError):
            return
        if self.udp_peer is not None and peer != self.udp_peer or self.client is not None:
            self.refused_masters += 1
            return  # another master is served: ignored, as a second CONNECT on a bus
        offset = 0
        while offset + HEADER.size <= len(data):
            length, _ = HEADER.unpack_from(data, offset)
            packet = data[offset + HEADER.size:offset + HEADER.size + length]
            offset += HEADER.size + length
            if len(packet) < length:
                break
            if self.udp_peer is None:
                if packet[:1] != bytes([CMD["CONNECT"]]):
                    continue
                self.udp_peer, self.udp_ctr = peer, 0
                with self.out_lock:
                    self.pending.clear()
                self.log("info", f"XCP: UDP master from {peer[0]}:{peer[1]}")
            self.udp_heard = time.monotonic()
            reply = (bytes([0xFE, ERRORS["ERR_CMD_SYNTAX"]]) if length > a2l.MAX_CTO
                     else self.slave.handle(packet))
            if reply is not None:
                self._send_udp(reply)

    def _send_udp(self, packet: bytes) -> None:
        frame = HEADER.pack(len(packet), self.udp_ctr) + packet
        self.udp_ctr = (self.udp_ctr + 1) & 0xFFFF
        try:
            self.udp.sendto(frame, self.udp_peer)
        except (BlockingIOError, OSError):
            self.dropped += 1

    def _accept(self) -> None:
        try:
            conn, peer = self.listener.accept()
        except (BlockingIOError, OSError):
            return
        if self.client is not None or self.udp_peer is not None:
            self.refused_masters += 1
            busy = self.peer if self.client is not None else self.udp_peer
            self.log("warn", f"XCP: refused a second master from {peer[0]}:{peer[1]} (one is "
                     f"connected from {busy[0]}:{busy[1]})")
            conn.close()
            return
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.client, self.peer = conn, peer
        self.inbuf.clear()
        self.outbuf.clear()
        with self.out_lock:
            self.pending.clear()
        self.ctr = 0
        self.selector.register(conn, selectors.EVENT_READ, "client")
        self.log("info", f"XCP: master connected from {peer[0]}:{peer[1]}")

    def _drop_client(self) -> None:
        if self.client is None:
            return
        try:
            self.selector.unregister(self.client)
        except (KeyError, ValueError, OSError):
            pass
        try:
            self.client.close()
        except OSError:
            pass
        self.log("info", f"XCP: master {self.peer[0]}:{self.peer[1]} went away")
        self.client = self.peer = None
        self.slave.reset()

    def _receive(self) -> None:
        data = self.client.recv(65536)
        if not data:
            self._drop_client()
            return
        self.inbuf += data
        while len(self.inbuf) >= HEADER.size:
            length, _ = HEADER.unpack_from(self.inbuf)
            if len(self.inbuf) < HEADER.size + length:
                break
            packet = bytes(self.inbuf[HEADER.size:HEADER.size + length])
            del self.inbuf[:HEADER.size + length]
            if length > a2l.MAX_CTO:
                reply = (bytes([0xFE, ERRORS["ERR_CMD_SYNTAX"]])
                         if self.slave.connected else None)
            else:
                reply = self.slave.handle(packet)
            if reply is not None:
                self.outbuf += self._frame(reply)
        self._flush()

    def _queue_daq(self) -> None:
        if self.udp_peer is not None:
            with self.out_lock:
                packets, self.pending = list(self.pending), deque()
            for p in packets:
                self._send_udp(p)
            return
        if self.client is None:
            with self.out_lock:
                self.pending.clear()
            return
        with self.out_lock:
            while self.pending and len(self.outbuf) < MAX_PENDING:
                self.outbuf += self._frame(self.pending.popleft())
        self._flush()

    def _flush(self) -> None:
        if self.client is None:
            return
        if self.outbuf:
            try:
                sent = self.client.send(self.outbuf)
                del self.outbuf[:sent]
            except BlockingIOError:
                pass
        want = selectors.EVENT_READ | (selectors.EVENT_WRITE if self.outbuf else 0)
        self.selector.modify(self.client, want, "client")


def parse_address(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """Parse ``[HOST:]PORT`` (``--xcp``); ValueError with a one-line message if invalid.

    >>> parse_address("5555"), parse_address("0.0.0.0:6000")
    (('127.0.0.1', 5555), ('0.0.0.0', 6000))
    """
    host, _, port = str(text).rpartition(":")
    host = host.strip("[]") or default_host
    try:
        number = int(port)
    except ValueError:
        raise ValueError(f"--xcp {text!r}: expected [HOST:]PORT with PORT a number") from None
    if not 0 <= number <= 65535:
        raise ValueError(f"--xcp {text!r}: port {number} must be 0 ... 65535")
    return host, number

