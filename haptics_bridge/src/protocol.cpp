#include "vh/haptics/protocol.h"

#include <cmath>

namespace vh::haptics {
namespace {

void PutU16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v & 0xFF);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
std::uint16_t GetU16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::int16_t GetI16(const std::uint8_t* p) noexcept { return static_cast<std::int16_t>(GetU16(p)); }

bool ValidNode(std::uint8_t node) noexcept { return node >= 1 && node <= 127; }

CanFrame Classic(std::uint32_t id, std::uint8_t len) noexcept {
  CanFrame f;
  f.id = id;
  f.len = len;
  return f;
}

Decoded Reject(FrameError e) noexcept {
  Decoded d;
  d.kind = FrameKind::kInvalid;
  d.error = e;
  return d;
}

// A classic frame of the base format with exactly `len` bytes (no FD, no RTR, no ext).
bool IsClassicWithLen(const CanFrame& f, int len) noexcept {
  return (f.flags & (kFrameFd | kFrameRtr | kFrameExtended | kFrameError)) == 0 && f.len == len;
}

// Expected length and byte offset of part `part` of a stream of `bytes` bytes.
bool StreamPart(const PdoLayout& layout, int bytes, int part, int* offset, int* len) noexcept {
  if (layout.fd) {
    if (part != 0) return false;
    *offset = 0;
    *len = FdLength(bytes);
    return true;
  }
  if (part < 0 || part > 1) return false;
  *offset = 8 * part;
  *len = part == 0 ? 8 : bytes - 8;
  return true;
}

// Checks the framing of a PDO part and returns the layout it was sent with.
bool CheckPdoFraming(const CanFrame& f, int num_joints, int bytes, int part, PdoLayout* layout,
                     int* offset) noexcept {
  if (f.flags & (kFrameRtr | kFrameExtended | kFrameError)) return false;
  layout->num_joints = num_joints;
  layout->fd = (f.flags & kFrameFd) != 0;
  int len = 0;
  if (!StreamPart(*layout, bytes, part, offset, &len)) return false;
  if (f.len != len) return false;
  // FD padding must be zero.
  if (layout->fd) {
    for (int i = bytes; i < len; ++i) {
      if (f.data[i] != 0) return false;
    }
  }
  return true;
}

Decoded DecodeCommandPart(const CanFrame& f, const DecodeContext& ctx, int part) noexcept {
  PdoLayout layout;
  int offset = 0;
  const int bytes = 2 * ctx.num_joints + 1;
  if (!CheckPdoFraming(f, ctx.num_joints, bytes, part, &layout, &offset)) {
    return Reject(FrameError::kMalformed);
  }
  Decoded d;
  d.kind = FrameKind::kCommandPart;
  d.node = ctx.device_node;
  d.part = part;
  d.fd = layout.fd;
  const int end = offset + (layout.fd ? bytes : f.len);  // stream bytes in this frame
  d.first_joint = offset / 2;
  const int last_joint_end = std::min(end, 2 * ctx.num_joints);
  d.joint_count = (last_joint_end - offset) / 2;
  for (int j = 0; j < d.joint_count; ++j) {
    const std::int16_t raw = GetI16(&f.data[2 * j]);
    if (raw < -kTorqueMaxRaw || raw > kTorqueMaxRaw) return Reject(FrameError::kOutOfRange);
    d.command.torque_Nm[d.first_joint + j] = raw * kTorqueLsb_Nm;
  }
  if (end > 2 * ctx.num_joints) {
    const std::uint8_t control = f.data[2 * ctx.num_joints - offset];
    if (control & ~kControlValidMask) return Reject(FrameError::kMalformed);
    d.command.control = control;
    d.has_control = true;
  }
  return d;
}

Decoded DecodeFeedbackPart(const CanFrame& f, const DecodeContext& ctx, int part) noexcept {
  PdoLayout layout;
  int offset = 0;
  const int bytes = 2 * ctx.num_joints + 2;
  if (!CheckPdoFraming(f, ctx.num_joints, bytes, part, &layout, &offset)) {
    return Reject(FrameError::kMalformed);
  }
  Decoded d;
  d.kind = FrameKind::kFeedbackPart;
  d.node = ctx.device_node;
  d.part = part;
  d.fd = layout.fd;
  int first_byte = offset;
  if (offset == 0) {
    d.feedback.status = GetU16(&f.data[0]);
    if (d.feedback.status & kStatusReservedMask) return Reject(FrameError::kMalformed);
    first_byte = 2;
  }
  const int end = offset + (layout.fd ? bytes : f.len);
  d.first_joint = (first_byte - 2) / 2;
  d.joint_count = (end - first_byte) / 2;
  for (int j = 0; j < d.joint_count; ++j) {
    const std::int16_t raw = GetI16(&f.data[first_byte - offset + 2 * j]);
    const int joint = d.first_joint + j;
    if (raw == kPositionInvalidRaw) {
      d.feedback.position_valid[joint] = false;
      d.feedback.position_rad[joint] = 0.0;
      continue;
    }
    if (raw < -kPositionMaxRaw || raw > kPositionMaxRaw) return Reject(FrameError::kOutOfRange);
    d.feedback.position_valid[joint] = true;
    d.feedback.position_rad[joint] = raw * kPositionLsb_rad;
  }
  return d;
}

// Worst-case stuff bits over `n` stuffed bits: one after every 4 bits after the first.
int StuffBits(int n) noexcept { return n > 0 ? (n - 1) / 4 : 0; }

}  // namespace

int FdLength(int bytes) noexcept {
  static constexpr int kLens[] = {8, 12, 16, 20, 24, 32, 48, 64};
  if (bytes <= 8) return bytes < 0 ? 0 : bytes;
  for (int l : kLens) {
    if (l >= bytes) return l;
  }
  return 64;
}

bool TorqueToRaw(double torque_Nm, std::int16_t* raw) noexcept {
  if (!std::isfinite(torque_Nm)) return false;
  const double r = std::round(torque_Nm / kTorqueLsb_Nm);
  if (r < -kTorqueMaxRaw || r > kTorqueMaxRaw) return false;
  *raw = static_cast<std::int16_t>(r);
  return true;
}

bool PositionToRaw(double position_rad, std::int16_t* raw) noexcept {
  if (!std::isfinite(position_rad)) return false;
  const double r = std::round(position_rad / kPositionLsb_rad);
  if (r < -kPositionMaxRaw || r > kPositionMaxRaw) return false;
  *raw = static_cast<std::int16_t>(r);
  return true;
}

bool EncodeNmt(NmtCommand cmd, std::uint8_t node, CanFrame* out) noexcept {
  if (node > 127) return false;  // 0 = all nodes
  switch (cmd) {
    case NmtCommand::kStart:
    case NmtCommand::kStop:
    case NmtCommand::kEnterPreOperational:
    case NmtCommand::kResetNode:
    case NmtCommand::kResetCommunication:
      break;
    default:
      return false;
  }
  *out = Classic(kCobNmt, 2);
  out->data[0] = static_cast<std::uint8_t>(cmd);
  out->data[1] = node;
  return true;
}

bool EncodeSync(std::uint8_t counter, CanFrame* out) noexcept {
  if (counter < 1 || counter > kSyncCounterMax) return false;
  *out = Classic(kCobSync, 1);
  out->data[0] = counter;
  return true;
}

bool EncodeHeartbeat(std::uint8_t node, NmtState state, CanFrame* out) noexcept {
  if (!ValidNode(node)) return false;
  switch (state) {
    case NmtState::kBootUp:
    case NmtState::kStopped:
    case NmtState::kOperational:
    case NmtState::kPreOperational:
      break;
    default:
      return false;
  }
  *out = Classic(kCobHeartbeat + node, 1);
  out->data[0] = static_cast<std::uint8_t>(state);
  return true;
}

bool EncodeEmcy(std::uint8_t node, const Emcy& emcy, CanFrame* out) noexcept {
  if (!ValidNode(node)) return false;
  *out = Classic(kCobEmcy + node, 8);
  PutU16(&out->data[0], emcy.code);
  out->data[2] = emcy.error_register;
  out->data[3] = emcy.joint;
  PutU16(&out->data[4], static_cast<std::uint16_t>(emcy.value));
  return true;
}

bool EncodeSimControl(std::uint8_t node, SimCommand cmd, std::uint8_t joint,
                      CanFrame* out) noexcept {
  if (!ValidNode(node) || static_cast<std::uint8_t>(cmd) > 5) return false;
  *out = Classic(kSimControlBase + node, 2);
  out->flags = kFrameExtended;
  out->data[0] = static_cast<std::uint8_t>(cmd);
  out->data[1] = joint;
  return true;
}

bool EncodeCommand(const Command& cmd, const PdoLayout& layout, std::uint8_t node,
                   std::array<CanFrame, 2>* out) noexcept {
  if (!ValidNode(node) || layout.num_joints < kMinJoints || layout.num_joints > kMaxJoints) {
    return false;
  }
  if (cmd.control & ~kControlValidMask) return false;
  std::array<std::uint8_t, 16> stream{};
  for (int j = 0; j < layout.num_joints; ++j) {
    std::int16_t raw = 0;
    if (!TorqueToRaw(cmd.torque_Nm[j], &raw)) return false;
    PutU16(&stream[2 * j], static_cast<std::uint16_t>(raw));
  }
  const int bytes = layout.CommandBytes();
  stream[2 * layout.num_joints] = cmd.control;
  for (int part = 0; part < layout.FramesPerStream(); ++part) {
    int offset = 0, len = 0;
    StreamPart(layout, bytes, part, &offset, &len);
    CanFrame& f = (*out)[part];
    f = Classic((part == 0 ? kCobRpdo1 : kCobRpdo2) + node, static_cast<std::uint8_t>(len));
    if (layout.fd) f.flags = kFrameFd | kFrameBrs;
    for (int i = 0; i < len && offset + i < bytes; ++i) f.data[i] = stream[offset + i];
  }
  return true;
}

bool EncodeFeedback(const Feedback& fb, const PdoLayout& layout, std::uint8_t node,
                    std::array<CanFrame, 2>* out) noexcept {
  if (!ValidNode(node) || layout.num_joints < kMinJoints || layout.num_joints > kMaxJoints) {
    return false;
  }
  if (fb.status & kStatusReservedMask) return false;
  std::array<std::uint8_t, 16> stream{};
  PutU16(&stream[0], fb.status);
  for (int j = 0; j < layout.num_joints; ++j) {
    std::int16_t raw = kPositionInvalidRaw;
    if (fb.position_valid[j] && !PositionToRaw(fb.position_rad[j], &raw)) return false;
    PutU16(&stream[2 + 2 * j], static_cast<std::uint16_t>(raw));
  }
  const int bytes = layout.FeedbackBytes();
  for (int part = 0; part < layout.FramesPerStream(); ++part) {
    int offset = 0, len = 0;
    StreamPart(layout, bytes, part, &offset, &len);
    CanFrame& f = (*out)[part];
    f = Classic((part == 0 ? kCobTpdo1 : kCobTpdo2) + node, static_cast<std::uint8_t>(len));
    if (layout.fd) f.flags = kFrameFd | kFrameBrs;
    for (int i = 0; i < len && offset + i < bytes; ++i) f.data[i] = stream[offset + i];
  }
  return true;
}

Decoded DecodeFrame(const CanFrame& f, const DecodeContext& ctx) noexcept {
  if (ctx.num_joints < kMinJoints || ctx.num_joints > kMaxJoints) {
    return Reject(FrameError::kMalformed);
  }
  if (f.flags & kFrameError) {
    Decoded d;
    d.kind = FrameKind::kBusError;
    d.bus_errors = f.id;
    return d;
  }
  if (f.flags & kFrameExtended) {
    if (f.id == kSimControlBase + ctx.device_node) {
      if ((f.flags & (kFrameFd | kFrameRtr)) || f.len != 2) return Reject(FrameError::kMalformed);
      if (f.data[0] > static_cast<std::uint8_t>(SimCommand::kSilent)) {
        return Reject(FrameError::kOutOfRange);
      }
      Decoded d;
      d.kind = FrameKind::kSimControl;
      d.node = ctx.device_node;
      d.sim_command = static_cast<SimCommand>(f.data[0]);
      d.sim_joint = f.data[1];
      if ((d.sim_command == SimCommand::kOverTemperature ||
           d.sim_command == SimCommand::kEncoderLoss) &&
          d.sim_joint >= ctx.num_joints) {
        return Reject(FrameError::kOutOfRange);
      }
      return d;
    }
    return Reject(FrameError::kUnknownId);
  }
  const std::uint32_t id = f.id;
  const std::uint8_t node = ctx.device_node;
  if (id > 0x7FF) return Reject(FrameError::kMalformed);
  if (id == kCobNmt) {
    if (!IsClassicWithLen(f, 2)) return Reject(FrameError::kMalformed);
    const std::uint8_t cs = f.data[0];
    if (cs != 0x01 && cs != 0x02 && cs != 0x80 && cs != 0x81 && cs != 0x82) {
      return Reject(FrameError::kOutOfRange);
    }
    if (f.data[1] > 127) return Reject(FrameError::kOutOfRange);
    Decoded d;
    d.kind = FrameKind::kNmt;
    d.nmt_command = static_cast<NmtCommand>(cs);
    d.node = f.data[1];
    return d;
  }
  if (id == kCobSync) {
    if (!IsClassicWithLen(f, 1)) return Reject(FrameError::kMalformed);
    if (f.data[0] < 1 || f.data[0] > kSyncCounterMax) return Reject(FrameError::kOutOfRange);
    Decoded d;
    d.kind = FrameKind::kSync;
    d.sync_counter = f.data[0];
    return d;
  }
  if (id == kCobHeartbeat + node || id == kCobHeartbeat + kMasterNodeId) {
    if (!IsClassicWithLen(f, 1)) return Reject(FrameError::kMalformed);
    const std::uint8_t s = f.data[0];
    if (s != 0x00 && s != 0x04 && s != 0x05 && s != 0x7F) return Reject(FrameError::kOutOfRange);
    Decoded d;
    d.kind = FrameKind::kHeartbeat;
    d.node = static_cast<std::uint8_t>(id - kCobHeartbeat);
    d.nmt_state = static_cast<NmtState>(s);
    return d;
  }
  if (id == kCobEmcy + node) {
    if (!IsClassicWithLen(f, 8)) return Reject(FrameError::kMalformed);
    if (f.data[6] != 0 || f.data[7] != 0) return Reject(FrameError::kMalformed);
    Decoded d;
    d.kind = FrameKind::kEmcy;
    d.node = node;
    d.emcy.code = GetU16(&f.data[0]);
    d.emcy.error_register = f.data[2];
    d.emcy.joint = f.data[3];
    d.emcy.value = GetI16(&f.data[4]);
    if (d.emcy.joint != kEmcyNoJoint && d.emcy.joint >= ctx.num_joints) {
      return Reject(FrameError::kOutOfRange);
    }
    return d;
  }
  if (id == kCobRpdo1 + node) return DecodeCommandPart(f, ctx, 0);
  if (id == kCobRpdo2 + node) return DecodeCommandPart(f, ctx, 1);
  if (id == kCobTpdo1 + node) return DecodeFeedbackPart(f, ctx, 0);
  if (id == kCobTpdo2 + node) return DecodeFeedbackPart(f, ctx, 1);
  return Reject(FrameError::kUnknownId);
}

FrameBits WorstCaseBits(const CanFrame& f) noexcept {
  FrameBits b;
  const bool ext = (f.flags & kFrameExtended) != 0;
  const int d = f.len;
  if (!(f.flags & kFrameFd)) {
    // SOF, id (11 or 11+SRR+IDE+18), RTR, IDE/r1, r0, DLC, data, CRC-15: stuffed.
    const int stuffed = (ext ? 54 : 34) + 8 * d;
    b.nominal_bits = stuffed + StuffBits(stuffed) + 13;
    return b;
  }
  // Arbitration: SOF, id, RRS, IDE, FDF, res, BRS (base 17 bits; extended adds SRR + 18).
  const int arb = ext ? 36 : 17;
  const int ctrl_data = 5 + 8 * d;  // ESI, DLC, data
  const int crc = d <= 16 ? 17 : 21;
  const int fixed_stuff = 1 + (4 + crc) / 4;
  const int data_phase = ctrl_data + StuffBits(ctrl_data + 1) + 4 + crc + fixed_stuff + 1;
  const int nominal = arb + arb / 4 + 12;  // + ACK, ACK delimiter, EOF, IFS
  if (f.flags & kFrameBrs) {
    b.nominal_bits = nominal;
    b.data_bits = data_phase;
  } else {
    b.nominal_bits = nominal + data_phase;
  }
  return b;
}

double FrameTime_s(const CanFrame& f, double nominal_bit_rate, double data_bit_rate) noexcept {
  const FrameBits b = WorstCaseBits(f);
  return b.nominal_bits / nominal_bit_rate + b.data_bits / data_bit_rate;
}

double ProfileCycleTime_s(int nj, bool fd) noexcept {
  CanFrame f;
  double t = 0;
  EncodeSync(1, &f);
  t += FrameTime_s(f, 1e6, 5e6);
  const PdoLayout layout{nj, fd};
  std::array<CanFrame, 2> frames;
  EncodeCommand(Command{}, layout, 0x10, &frames);
  for (int i = 0; i < layout.FramesPerStream(); ++i) t += FrameTime_s(frames[i], 1e6, 5e6);
  EncodeFeedback(Feedback{}, layout, 0x10, &frames);
  for (int i = 0; i < layout.FramesPerStream(); ++i) t += FrameTime_s(frames[i], 1e6, 5e6);
  EncodeHeartbeat(1, NmtState::kOperational, &f);
  return t + 2 * FrameTime_s(f, 1e6, 5e6) / 10;
}

}  // namespace vh::haptics
