"""The protobuf messages of the log's signal topics, and the schema MCAP stores for them.

The descriptors are built here at run time (no ``.proto`` compiler needed). The schema written
to the log is the ``FileDescriptorSet`` of this one file, which is what Foxglove and the MCAP
readers of other languages (``@mcap/core`` with ``protobufjs``, for example) decode with::

    syntax = "proto3";
    package rig;
    message RawChannel {                 // one channel of one AI block
      string name = 1;
      uint32 flags = 2;                  // 1 overrange, 2 fault
      double resolution = 3;             // SI units per code; 0 when the samples are floats
      repeated sint32 codes = 4;         // integer ADC codes (lossless), or
      repeated double values = 5;        // SI values where the backend gives floats
    }
    message RawBlock {                   // topic /raw: every AI block
      uint64 first_index = 1;
      uint32 samples = 2;
      repeated RawChannel channels = 3;
    }
    message DriveBlock {                 // topic /drive: every drive block
      uint64 first_index = 1;
      uint32 samples = 2;
      repeated float volts = 3;
    }
    message Signals {                    // topic /signals: one message per plotted sample
      double t_s = 1;                    // s from the run's start
      float base_acceleration_g = 2;
      float beam_velocity_mm_s = 3;
      float beam_displacement_mm = 4;
      float drive_v = 5;
                                         // 6 ...: a run's further channels, e.g. force_N
    }
"""

from __future__ import annotations

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

PACKAGE = "rig"
_T = descriptor_pb2.FieldDescriptorProto

MESSAGES = {
    "RawChannel": [("name", _T.TYPE_STRING, False), ("flags", _T.TYPE_UINT32, False),
                   ("resolution", _T.TYPE_DOUBLE, False), ("codes", _T.TYPE_SINT32, True),
                   ("values", _T.TYPE_DOUBLE, True)],
    "RawBlock": [("first_index", _T.TYPE_UINT64, False), ("samples", _T.TYPE_UINT32, False),
                 ("channels", ".rig.RawChannel", True)],
    "DriveBlock": [("first_index", _T.TYPE_UINT64, False), ("samples", _T.TYPE_UINT32, False),
                   ("volts", _T.TYPE_FLOAT, True)],
    "Signals": [("t_s", _T.TYPE_DOUBLE, False), ("base_acceleration_g", _T.TYPE_FLOAT, False),
                ("beam_velocity_mm_s", _T.TYPE_FLOAT, False),
                ("beam_displacement_mm", _T.TYPE_FLOAT, False), ("drive_v", _T.TYPE_FLOAT, False)],
}

def field_numbers(message: str) -> dict[str, int]:
    """A message's field numbers by name: its fields are numbered 1, 2, ... in ``MESSAGES``'
    order (as the descriptors below are built)."""
    return {name: k for k, (name, _kind, _rep) in enumerate(MESSAGES[message], start=1)}


#: ``Signals``' field numbers by name.
SIGNALS_FIELDS = field_numbers("Signals")


#: The most float fields ``Signals`` may have (a one-byte tag each: numbers up to 15).
MAX_SIGNALS_FIELD = 15


def signals_fields(extra: tuple[str, ...] = ()) -> dict[str, int]:
    """``Signals``' field numbers by name with ``extra`` float fields after its own (a run's
    channels of roles beyond the paper's rig, each its name and people's unit)."""
    fields = dict(SIGNALS_FIELDS)
    for k, name in enumerate(extra, start=len(SIGNALS_FIELDS) + 1):
        if name in fields or not name.isidentifier():
            raise ValueError(f"Signals field {name!r}: taken, or not an identifier")
        if k > MAX_SIGNALS_FIELD:
            raise ValueError(f"Signals has room for {MAX_SIGNALS_FIELD - len(SIGNALS_FIELDS)} "
                             "more fields")
        fields[name] = k
    return fields


def _file(extra: tuple[str, ...] = ()) -> descriptor_pb2.FileDescriptorProto:
    f = descriptor_pb2.FileDescriptorProto(name="rig_log.proto", package=PACKAGE,
                                           syntax="proto3")
    messages = dict(MESSAGES)
    messages["Signals"] = [*MESSAGES["Signals"], *((n, _T.TYPE_FLOAT, False) for n in extra)]
    signals_fields(extra)  # the names and the room checked
    for name, fields in messages.items():
        m = f.message_type.add(name=name)
        for number, (field, kind, repeated) in enumerate(fields, start=1):
            fd = m.field.add(name=field, number=number,
                             label=_T.LABEL_REPEATED if repeated else _T.LABEL_OPTIONAL)
            if isinstance(kind, str):
                fd.type, fd.type_name = _T.TYPE_MESSAGE, kind
            else:
                fd.type = kind
    return f


class LogMessages:
    """The message classes (``raw_block``, ``drive_block``, ``signals``) and the schema bytes,
    in a descriptor pool of their own (no process-wide registration). ``extra_signals``: float
    fields ``Signals`` carries after its own, for a run's further channels (the schema is
    the log's own, so Foxglove plots them by name)."""

    def __init__(self, extra_signals: tuple[str, ...] = ()) -> None:
        self.extra_signals = tuple(extra_signals)
        proto = _file(self.extra_signals)
        pool = descriptor_pool.DescriptorPool()
        pool.Add(proto)
        classes = {n: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"rig.{n}"))
                   for n in MESSAGES}
        self.raw_block = classes["RawBlock"]
        self.raw_channel = classes["RawChannel"]
        self.drive_block = classes["DriveBlock"]
        self.signals = classes["Signals"]
        self.schema = descriptor_pb2.FileDescriptorSet(file=[proto]).SerializeToString()

    @staticmethod
    def schema_name(message: str) -> str:
        return f"{PACKAGE}.{message}"

