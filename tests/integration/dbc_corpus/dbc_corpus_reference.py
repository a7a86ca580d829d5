#!/usr/bin/python3
"""canmatrix's view of DBC files, for the corpus cross-check (test_dbc_corpus.cpp).

usage: dbc_corpus_reference.py OUTDIR SEED DBC...

For each DBC writes OUTDIR/<stem>.json with canmatrix's parse, and OUTDIR/<stem>.log, a candump -L log of frames
that canmatrix encodes from random values of every signal (seeded: the same files every run), whose expected
decoding (canmatrix's own decode of the encoded bytes) is in the JSON beside the parse.

canmatrix drops a BO_ line it cannot read (an 11-bit id above 0x7FF without bit 31) and then files that
message's SG_ lines under the message before it. The script removes such BO_ blocks before canmatrix reads the
text and lists them under "canmatrix_refused_messages", so the parse it reports is canmatrix's reading of every
message it does read. Other lines canmatrix refuses are listed under "canmatrix_refused_lines", and the signals
among them under "canmatrix_refused_signals". canmatrix silently ignores a VAL_ line without its ';' (cairn reads
it up to the next statement): those signals are listed under "canmatrix_unterminated_values". canmatrix removes
VECTOR__INDEPENDENT_SIG_MSG only when its id reads as 0x40000000, which a 0xC0000000 id never does; the script
drops that pseudo message from the parse it reports either way (its count is "independent_signal_messages").
Texts (names, units, value descriptions) are canmatrix's, decoded as ISO-8859-1: one code point per byte.

Exit 77 when canmatrix is missing (the C++ test then skips visibly).
"""
import contextlib
import decimal
import io
import json
import os
import random
import re
import struct
import sys

try:
    with contextlib.redirect_stdout(sys.stderr):  # canmatrix prints plugin notes on import
        import canmatrix
        import canmatrix.formats.dbc
except ImportError as exc:  # pragma: no cover
    print("canmatrix missing: %s" % exc, file=sys.stderr)
    sys.exit(77)

FRAMES_PER_MESSAGE = 4
# canmatrix scales with Decimal; at the default 28 digits raw * factor + offset of a wide signal would round.
decimal.getcontext().prec = 120
BO_LINE = re.compile(rb"^BO_ +(\d+) +(\w+)")


def without_unreadable_messages(text):
    """The DBC without BO_ blocks whose id canmatrix refuses, and the names of those messages."""
    kept, refused, dropping = [], [], False
    for line in text.split(b"\n"):
        m = BO_LINE.match(line.strip())
        if m:
            raw = int(m.group(1))
            dropping = raw <= 0xFFFFFFFF and not raw & 0x80000000 and raw > 0x7FF and raw != 0x40000000
            if dropping:
                refused.append(m.group(2).decode("iso-8859-1"))
        elif dropping and not line.strip().startswith(b"SG_ "):
            dropping = False
        kept.append(b"" if dropping else line)  # blank lines keep canmatrix's line numbers those of the file
    return b"\n".join(kept), refused


def load(path):
    with open(path, "rb") as f:
        text, refused_messages = without_unreadable_messages(f.read())
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        db = canmatrix.formats.dbc.load(io.BytesIO(text), dbcImportEncoding="iso-8859-1")
    refused_lines = [int(n) for n in re.findall(r"error with line no: (\d+)", printed.getvalue())]
    lines = text.split(b"\n")
    unterminated = [[int(m.group(1)), m.group(2).decode("iso-8859-1")] for m in
                    (re.match(rb"^VAL_ +(\d+) +(\w+) ", l.strip()) for l in lines if not l.rstrip().endswith(b";")) if m]
    refused_signals = [m.group(1).decode("iso-8859-1") for m in
                       (re.match(rb"^SG_ +(\w+)", lines[n - 1].strip()) for n in refused_lines if n <= len(lines)) if m]
    return db, refused_messages, refused_lines, refused_signals, unterminated


def fits(frame, s):
    """Whether canmatrix can place the signal inside the frame (the same test cairn makes)."""
    start = s.get_startbit(bit_numbering=1)
    if s.is_little_endian:
        last = (start + s.size - 1) // 8
    else:
        last = ((start // 8) * 8 + (7 - start % 8) + s.size - 1) // 8
    return last < frame.size


def mux_of(s):
    if s.is_multiplexer and s.mux_val is None and not s.muxer_for_signal:
        return "switch"
    if s.is_multiplexer:
        return "multiplexed_switch"
    return "multiplexed" if s.mux_val is not None or s.muxer_for_signal else "plain"


def signal_json(frame, s):
    return {
        "name": s.name,
        "start_bit": s.get_startbit(bit_numbering=1),
        "length": s.size,
        "little_endian": bool(s.is_little_endian),
        "signed": bool(s.is_signed),
        "float": bool(s.is_float),
        "factor": str(s.factor),
        "offset": str(s.offset),
        "min": str(s.min),
        "max": str(s.max),
        "unit": s.unit,
        "mux": mux_of(s),
        "mux_value": s.mux_val,
        "mux_switch": s.muxer_for_signal,
        "mux_ranges": [list(r) for r in s.mux_val_grp],
        "values": {str(int(k)): v for k, v in s.values.items()},
        "fits": fits(frame, s),
    }


def random_raw(rng, s):
    if s.is_float:
        return rng.uniform(-1e3, 1e3)
    if s.is_signed:
        return rng.randint(-(1 << (s.size - 1)), (1 << (s.size - 1)) - 1)
    return rng.randint(0, (1 << s.size) - 1)


def raw_bits(d):
    if d.signal.is_float:
        return int.from_bytes(struct.pack(">f" if d.signal.size == 32 else ">d", d.raw_value), "big")
    return int(d.raw_value) % (1 << d.signal.size)


def encode_frames(rng, frame):
    """Frames of random physical values of every placeable signal, and canmatrix's decoding of each. canmatrix
    cannot decode a frame holding a signal it cannot place, so those are left out of the frame meanwhile."""
    everything = frame.signals
    frame.signals = [s for s in everything if fits(frame, s)]
    try:
        return encode_placeable(rng, frame)
    finally:
        frame.signals = everything


def encode_placeable(rng, frame):
    signals = frame.signals
    if not signals or frame.size == 0:
        return []
    switch = next((s for s in signals if s.is_multiplexer), None)
    mux_values = sorted({s.mux_val for s in signals if s.mux_val is not None})
    out = []
    for k in range(FRAMES_PER_MESSAGE):
        # canmatrix's Frame.encode takes raw values (and keeps the multiplexed ones of the switch's value).
        raw = {s.name: random_raw(rng, s) for s in signals}
        if switch is not None and mux_values and not frame.is_complex_multiplexed:
            raw[switch.name] = mux_values[k % len(mux_values)]
        try:
            data = bytes(frame.encode(raw))
        except canmatrix.EncodingComplexMultiplexed:
            data = bytes(frame.signals_to_bytes(raw))
        decoded = frame.decode(data)
        out.append({
            "data": data.hex().upper(),
            "signals": {n: [str(raw_bits(d)), str(d.phys_value)] for n, d in sorted(decoded.items())},
        })
    return out


def candump_line(index, frame, data_hex):
    ident = ("%08X" if frame.arbitration_id.extended else "%03X") % frame.arbitration_id.id
    sep = "##0" if frame.size > 8 else "#"
    return "(%d.%06d) can0 %s%s%s" % (index // 1000, (index % 1000) * 1000, ident, sep, data_hex)


def main():
    if len(sys.argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    outdir, seed = sys.argv[1], int(sys.argv[2])
    for path in sys.argv[3:]:
        rng = random.Random("%d:%s" % (seed, os.path.basename(path)))
        db, refused_messages, refused_lines, refused_signals, unterminated = load(path)
        messages, log, index = [], [], 0
        independent = [f for f in db.frames if f.name == "VECTOR__INDEPENDENT_SIG_MSG"]
        for frame in db.frames:
            if frame in independent:
                continue
            frames = encode_frames(rng, frame)
            for f in frames:
                log.append(candump_line(index, frame, f["data"]))
                f["index"] = index
                index += 1
            messages.append({
                "name": frame.name,
                "id": frame.arbitration_id.id,
                "extended": bool(frame.arbitration_id.extended),
                "length": frame.size,
                "cycle_time": frame.cycle_time,
                "complex_multiplexed": bool(frame.is_complex_multiplexed),
                "signals": [signal_json(frame, s) for s in frame.signals],
                "frames": frames,
            })
        stem = os.path.splitext(os.path.basename(path))[0]
        with open(os.path.join(outdir, stem + ".json"), "w") as f:
            json.dump({"file": path, "canmatrix_refused_messages": refused_messages,
                       "canmatrix_refused_lines": refused_lines, "canmatrix_refused_signals": refused_signals,
                       "canmatrix_unterminated_values": unterminated,
                       "independent_signal_messages": len(independent), "messages": messages}, f)
        with open(os.path.join(outdir, stem + ".log"), "w") as f:
            f.write("\n".join(log) + ("\n" if log else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
