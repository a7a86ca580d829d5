#!/usr/bin/env node
// Decodes cairn's MAVLink frames with node-mavlink, an implementation written from the official XML and
// independent of cairn's encoder, for mavlink_decode_test.cpp.
//
//   node decode_mavlink.js NODE_MODULES IN OUT
//
// IN holds datagrams, each as a little-endian u16 length and the datagram's bytes. Every datagram is checked on
// its own (one MAVLink 2 frame filling it exactly, its CRC with the CRC_EXTRA of the official definition:
// MavLinkPacketSplitter.validatePacket, no lax mode) and decoded field by field with node-mavlink's
// deserialiser and the mavlink-mappings field tables (wire order of the XML). The whole capture also runs through
// node-mavlink's stream parser (the splitter and parser createMavLinkStream pipes), whose counts of valid and
// invalid frames are reported.
// OUT is JSON: {frames: [{verdict, length_ok, header, message, fields}], stream: {valid, invalid, unknown},
// crc_extra: {HEARTBEAT, ODOMETRY}}. Floats are plain JSON numbers except NaN and infinities (strings);
// u64 values are decimal strings.
'use strict';

const fs = require('fs');
const path = require('path');
const { Readable } = require('stream');

const [modules, input, output] = process.argv.slice(2);
if (!modules || !input || !output) {
  process.stderr.write('usage: node decode_mavlink.js NODE_MODULES IN OUT\n');
  process.exit(2);
}
const mavlink = require(path.join(modules, 'node-mavlink'));
const { MavLinkPacketSplitter, MavLinkPacketParser, MavLinkProtocolV2, minimal, common } = mavlink;
const REGISTRY = { ...minimal.REGISTRY, ...common.REGISTRY };
const VALID = 0;  // node-mavlink's PacketValidationResult.VALID (not exported)

function datagrams(bytes) {
  const out = [];
  let at = 0;
  while (at + 2 <= bytes.length) {
    const n = bytes.readUInt16LE(at);
    out.push(bytes.subarray(at + 2, at + 2 + n));
    at += 2 + n;
  }
  return out;
}

function plain(value) {
  if (typeof value === 'bigint') return value.toString();
  if (typeof value === 'number' && !Number.isFinite(value)) return String(value);
  if (Array.isArray(value)) return value.map(plain);
  return value;
}

function decode(datagram, splitter) {
  const frame = { verdict: 'not-mavlink2', length_ok: false };
  if (datagram.length < MavLinkProtocolV2.PAYLOAD_OFFSET + 2 || datagram[0] !== MavLinkProtocolV2.START_BYTE) {
    return frame;
  }
  frame.length_ok = splitter.readPacketLength(datagram, MavLinkProtocolV2) === datagram.length;
  const verdict = splitter.validatePacket(datagram, MavLinkProtocolV2);
  frame.verdict = verdict === VALID ? 'valid' : verdict === 1 ? 'invalid' : 'unknown';
  const protocol = new MavLinkProtocolV2();
  const header = protocol.header(datagram);
  frame.header = {
    length: header.payloadLength, incompat_flags: header.incompatibilityFlags,
    compat_flags: header.compatibilityFlags, seq: header.seq, sysid: header.sysid, compid: header.compid,
    msgid: header.msgid,
  };
  const clazz = REGISTRY[header.msgid];
  if (verdict !== VALID || !clazz || !frame.length_ok) return frame;
  frame.message = clazz.MSG_NAME;
  const data = protocol.data(protocol.payload(datagram), clazz);
  frame.fields = {};
  for (const field of clazz.FIELDS) frame.fields[field.source] = plain(data[field.name]);
  return frame;
}

const all = datagrams(fs.readFileSync(input));
const splitter = new MavLinkPacketSplitter({}, { onCrcError: () => {} });
const result = {
  frames: all.map((d) => decode(d, splitter)),
  crc_extra: { HEARTBEAT: minimal.Heartbeat.MAGIC_NUMBER, ODOMETRY: common.Odometry.MAGIC_NUMBER },
  stream: { valid: 0, invalid: 0, unknown: 0 },
};

// The stream path of node-mavlink (what createMavLinkStream pipes), keeping the splitter for its counts.
let parsed = 0;
const streamSplitter = new MavLinkPacketSplitter({}, { onCrcError: () => {} });
const parser = Readable.from(all.length > 0 ? [Buffer.concat(all)] : [])
  .pipe(streamSplitter)
  .pipe(new MavLinkPacketParser());
parser.on('data', () => { parsed += 1; });
parser.on('end', () => {
  result.stream = {
    valid: parsed, invalid: streamSplitter.invalidPackages, unknown: streamSplitter.unknownPackagesCount,
  };
  fs.writeFileSync(output, JSON.stringify(result));
});
