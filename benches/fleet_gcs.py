"""A ground station for a whole fleet on one UDP socket, as the fleet benchmarks use it: it arms
and takes off every vehicle of ``svquad --count N --gcs 127.0.0.1:PORT`` and counts the ones it
hears from and the ones it sees in the air.

Vehicle i sends its GCS link from 127.0.0.1:18570+i (PX4 SITL's ports), so it is told there,
whether or not its heartbeat made it through the flood, and known by that port: its system id
is 1+i, past 254 starting again at 1 (svquad's rule for big fleets).
"""

import math
import os
import socket

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402


class FleetGcs:
    def __init__(self, count):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 24)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.mav.robust_parsing = True
        self.addrs = {i: ("127.0.0.1", 18570 + i) for i in range(count)}
        self.vehicle_at = {port: i for i, (_, port) in self.addrs.items()}
        self.seen, self.flying = set(), set()
        heartbeat = self.mav.heartbeat_encode(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
        ).pack(self.mav)
        # As QGroundControl's Takeoff action: arm, then NAV_TAKEOFF to the default altitude.
        self.frames = {}
        for i in self.addrs:
            sysid = i % 254 + 1
            arm = self.mav.command_long_encode(
                sysid, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0
            )
            takeoff = self.mav.command_long_encode(
                sysid, 1, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0,
                math.nan, math.nan, math.nan, math.nan,
            )
            self.frames[i] = [heartbeat, arm.pack(self.mav), takeoff.pack(self.mav)]

    def tell(self):
        """Sends the takeoff to every vehicle not yet seen in the air (call it every half second
        or so: a command lost in a full socket buffer is sent again, as a GCS retries)."""
        for i, addr in self.addrs.items():
            if i not in self.flying:
                for frame in self.frames[i]:
                    try:
                        self.sock.sendto(frame, addr)
                    except OSError:
                        pass

    def listen(self, bursts=400):
        """Reads what has come, up to `bursts` datagrams; the kernel drops what it leaves, and
        the ground station's Python does not take the cores the benchmark measures."""
        for _ in range(bursts):
            try:
                data, (_, port) = self.sock.recvfrom(65536)
            except (socket.timeout, BlockingIOError):
                return
            i = self.vehicle_at.get(port)
            if i is None:
                continue
            self.seen.add(i)
            # A vehicle seen in the air has answered what the benchmark asks of it: its
            # datagrams are read (so that the kernel does not drop them unread) but not parsed,
            # which would cost the ground station's Python more than the fleet it measures.
            if i in self.flying:
                continue
            for msg in self.mav.parse_buffer(data) or []:
                if msg.get_type() == "GLOBAL_POSITION_INT" and msg.relative_alt > 1000:
                    self.flying.add(i)

    def close(self):
        self.sock.close()
