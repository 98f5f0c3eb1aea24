"""Both ends of a GCS link in memory, with real MAVLink bytes in between.

Messages a test sends "from the GCS" are packed by a GCS-side ``MAVLink`` instance and parsed back
by the autopilot side, so the services receive exactly what pymavlink decodes off the wire;
messages the services send are packed as the autopilot (system 1, component 1) and parsed by the
GCS side into ``sent``.
"""
from pymavlink.dialects.v20 import common as mavlink

AP_SYS, AP_COMP = 1, 1
GCS_SYS, GCS_COMP = 255, 190


class Wire:
    def __init__(self):
        self._ap = mavlink.MAVLink(None, srcSystem=AP_SYS, srcComponent=AP_COMP)
        self._gcs = {}
        self.sent = []

    def from_gcs(self, msg, sysid=GCS_SYS, compid=GCS_COMP):
        """``msg`` as the autopilot receives it from GCS ``(sysid, compid)``."""
        mav = self._gcs.setdefault((sysid, compid),
                                   mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid))
        return mavlink.MAVLink(None).parse_char(bytes(msg.pack(mav)))

    def send(self, msg):
        """The services' ``send``: pack as the autopilot, parse as a GCS would."""
        self.sent.append(mavlink.MAVLink(None).parse_char(bytes(msg.pack(self._ap))))

    def take(self, *types):
        """Remove and return the sent messages (only those of ``types`` if given)."""
        out = [m for m in self.sent if not types or m.get_type() in types]
        self.sent = [m for m in self.sent if types and m.get_type() not in types]
        return out

    def types(self):
        return [m.get_type() for m in self.sent]
