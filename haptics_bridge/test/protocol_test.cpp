// Encode/decode of the exoskeleton profile: every field at its limits, round trips,
// rejection of malformed / unknown / out-of-range frames, and the bus-load formulas
// against the hand computation of PROTOCOL.md section 6.
#include "vh/haptics/protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace vh::haptics {
namespace {

DecodeContext Ctx(int nj = 7, std::uint8_t node = kDefaultDeviceNodeId) {
  DecodeContext c;
  c.num_joints = nj;
  c.device_node = node;
  return c;
}

CanFrame Raw(std::uint32_t id, std::initializer_list<std::uint8_t> bytes, std::uint8_t flags = 0) {
  CanFrame f;
  f.id = id;
  f.flags = flags;
  f.len = static_cast<std::uint8_t>(bytes.size());
  int i = 0;
  for (auto b : bytes) f.data[i++] = b;
  return f;
}

TEST(Scaling, TorqueRawLimitsAndRounding) {
  std::int16_t raw = 0;
  ASSERT_TRUE(TorqueToRaw(30.0, &raw));
  EXPECT_EQ(raw, 30000);
  ASSERT_TRUE(TorqueToRaw(-30.0, &raw));
  EXPECT_EQ(raw, -30000);
  ASSERT_TRUE(TorqueToRaw(0.0014, &raw));
  EXPECT_EQ(raw, 1);
  ASSERT_TRUE(TorqueToRaw(-0.0016, &raw));
  EXPECT_EQ(raw, -2);
  EXPECT_FALSE(TorqueToRaw(30.001, &raw));
  EXPECT_FALSE(TorqueToRaw(-30.001, &raw));
  EXPECT_FALSE(TorqueToRaw(std::numeric_limits<double>::quiet_NaN(), &raw));
  EXPECT_FALSE(TorqueToRaw(std::numeric_limits<double>::infinity(), &raw));
}

TEST(Scaling, PositionRawLimits) {
  std::int16_t raw = 0;
  ASSERT_TRUE(PositionToRaw(3.1416, &raw));
  EXPECT_EQ(raw, 31416);
  ASSERT_TRUE(PositionToRaw(-3.1416, &raw));
  EXPECT_EQ(raw, -31416);
  EXPECT_FALSE(PositionToRaw(3.1417, &raw));
  EXPECT_FALSE(PositionToRaw(-3.1417, &raw));
  EXPECT_FALSE(PositionToRaw(std::nan(""), &raw));
}

TEST(Nmt, EveryCommandAndNodeLimits) {
  for (NmtCommand c : {NmtCommand::kStart, NmtCommand::kStop, NmtCommand::kEnterPreOperational,
                       NmtCommand::kResetNode, NmtCommand::kResetCommunication}) {
    for (std::uint8_t node : {0, 1, 127}) {
      CanFrame f;
      ASSERT_TRUE(EncodeNmt(c, node, &f));
      EXPECT_EQ(f.id, 0x000u);
      EXPECT_EQ(f.len, 2);
      const Decoded d = DecodeFrame(f, Ctx());
      ASSERT_EQ(d.kind, FrameKind::kNmt);
      EXPECT_EQ(d.nmt_command, c);
      EXPECT_EQ(d.node, node);
    }
  }
  CanFrame f;
  EXPECT_FALSE(EncodeNmt(NmtCommand::kStart, 128, &f));
  EXPECT_FALSE(EncodeNmt(static_cast<NmtCommand>(0x03), 1, &f));
  EXPECT_EQ(DecodeFrame(Raw(0x000, {0x03, 0x10}), Ctx()).error, FrameError::kOutOfRange);
  EXPECT_EQ(DecodeFrame(Raw(0x000, {0x01, 0x80}), Ctx()).error, FrameError::kOutOfRange);
  EXPECT_EQ(DecodeFrame(Raw(0x000, {0x01}), Ctx()).error, FrameError::kMalformed);
  EXPECT_EQ(DecodeFrame(Raw(0x000, {0x01, 0x10}, kFrameRtr), Ctx()).error, FrameError::kMalformed);
}

TEST(Sync, CounterLimits) {
  for (std::uint8_t c : {1, 240}) {
    CanFrame f;
    ASSERT_TRUE(EncodeSync(c, &f));
    EXPECT_EQ(f.id, 0x080u);
    EXPECT_EQ(f.len, 1);
    const Decoded d = DecodeFrame(f, Ctx());
    ASSERT_EQ(d.kind, FrameKind::kSync);
    EXPECT_EQ(d.sync_counter, c);
  }
  CanFrame f;
  EXPECT_FALSE(EncodeSync(0, &f));
  EXPECT_FALSE(EncodeSync(241, &f));
  EXPECT_EQ(DecodeFrame(Raw(0x080, {0}), Ctx()).error, FrameError::kOutOfRange);
  EXPECT_EQ(DecodeFrame(Raw(0x080, {241}), Ctx()).error, FrameError::kOutOfRange);
  EXPECT_EQ(DecodeFrame(Raw(0x080, {}), Ctx()).error, FrameError::kMalformed);
  EXPECT_EQ(DecodeFrame(Raw(0x080, {1}, kFrameFd), Ctx()).error, FrameError::kMalformed);
}

TEST(Heartbeat, StatesAndNodeLimits) {
  for (std::uint8_t node : {1, 127}) {
    for (NmtState s : {NmtState::kBootUp, NmtState::kStopped, NmtState::kOperational,
                       NmtState::kPreOperational}) {
      CanFrame f;
      ASSERT_TRUE(EncodeHeartbeat(node, s, &f));
      EXPECT_EQ(f.id, 0x700u + node);
      const Decoded d = DecodeFrame(f, Ctx(7, node == 1 ? 0x10 : node));
      ASSERT_EQ(d.kind, FrameKind::kHeartbeat);
      EXPECT_EQ(d.node, node);
      EXPECT_EQ(d.nmt_state, s);
    }
  }
  CanFrame f;
  EXPECT_FALSE(EncodeHeartbeat(0, NmtState::kOperational, &f));
  EXPECT_FALSE(EncodeHeartbeat(128, NmtState::kOperational, &f));
  EXPECT_FALSE(EncodeHeartbeat(5, static_cast<NmtState>(0x06), &f));
  EXPECT_EQ(DecodeFrame(Raw(0x710, {0x06}), Ctx()).error, FrameError::kOutOfRange);
  EXPECT_EQ(DecodeFrame(Raw(0x710, {0x05, 0}), Ctx()).error, FrameError::kMalformed);
  // A heartbeat of another node is an unknown id for this decoder.
  EXPECT_EQ(DecodeFrame(Raw(0x711, {0x05}), Ctx()).error, FrameError::kUnknownId);
}

TEST(Emcy, FieldsAtLimits) {
  for (const Emcy e : {Emcy{0x0000, 0x00, 0, -32768}, Emcy{0xFFFF, 0xFF, 6, 32767},
                       Emcy{kEmcyOverTemperature, kErrRegTemperature, kEmcyNoJoint, 850}}) {
    CanFrame f;
    ASSERT_TRUE(EncodeEmcy(0x10, e, &f));
    EXPECT_EQ(f.id, 0x090u);
    EXPECT_EQ(f.len, 8);
    const Decoded d = DecodeFrame(f, Ctx());
    ASSERT_EQ(d.kind, FrameKind::kEmcy);
    EXPECT_EQ(d.emcy.code, e.code);
    EXPECT_EQ(d.emcy.error_register, e.error_register);
    EXPECT_EQ(d.emcy.joint, e.joint);
    EXPECT_EQ(d.emcy.value, e.value);
  }
  // Little endian on the wire: 0x4210 -> 10 42.
  CanFrame f;
  EncodeEmcy(0x10, Emcy{0x4210, 0x09, 3, 850}, &f);
  EXPECT_EQ(f.data[0], 0x10);
  EXPECT_EQ(f.data[1], 0x42);
  EXPECT_EQ(f.data[4], 0x52);  // 850 = 0x0352
  EXPECT_EQ(f.data[5], 0x03);
  // Joint 7 does not exist on a 7-joint arm; reserved bytes must be 0.
  EXPECT_EQ(DecodeFrame(Raw(0x090, {0x10, 0x42, 0, 7, 0, 0, 0, 0}), Ctx()).error,
            FrameError::kOutOfRange);
  EXPECT_EQ(DecodeFrame(Raw(0x090, {0x10, 0x42, 0, 1, 0, 0, 0, 1}), Ctx()).error,
            FrameError::kMalformed);
  EXPECT_EQ(DecodeFrame(Raw(0x090, {0x10, 0x42, 0, 1, 0, 0, 0}), Ctx()).error,
            FrameError::kMalformed);
}

TEST(Command, FrameSizesClassicAndFd) {
  struct Case {
    int nj;
    bool fd;
    int len0, len1;
  };
  for (const Case c : {Case{4, false, 8, 1}, Case{5, false, 8, 3}, Case{7, false, 8, 7},
                       Case{4, true, 12, 0}, Case{6, true, 16, 0}, Case{7, true, 16, 0}}) {
    Command cmd;
    std::array<CanFrame, 2> f;
    ASSERT_TRUE(EncodeCommand(cmd, PdoLayout{c.nj, c.fd}, 0x10, &f));
    EXPECT_EQ(f[0].id, 0x210u);
    EXPECT_EQ(f[0].len, c.len0) << c.nj << " fd " << c.fd;
    EXPECT_EQ((f[0].flags & kFrameFd) != 0, c.fd);
    if (!c.fd) {
      EXPECT_EQ(f[1].id, 0x310u);
      EXPECT_EQ(f[1].len, c.len1);
    }
  }
}

TEST(Command, EveryTorqueFieldAtItsLimitsRoundTrips) {
  for (int nj = kMinJoints; nj <= kMaxJoints; ++nj) {
    for (bool fd : {false, true}) {
      for (double edge : {kTorqueMax_Nm, -kTorqueMax_Nm, 0.001, 0.0}) {
        for (int j = 0; j < nj; ++j) {
          Command cmd;
          for (int k = 0; k < nj; ++k) cmd.torque_Nm[k] = (k == j) ? edge : -0.5 * k;
          cmd.control = kControlEnable | kControlFaultReset;
          std::array<CanFrame, 2> f;
          const PdoLayout layout{nj, fd};
          ASSERT_TRUE(EncodeCommand(cmd, layout, 0x10, &f));
          Command got;
          bool control = false;
          for (int p = 0; p < layout.FramesPerStream(); ++p) {
            const Decoded d = DecodeFrame(f[p], Ctx(nj));
            ASSERT_EQ(d.kind, FrameKind::kCommandPart) << static_cast<int>(d.error);
            EXPECT_EQ(d.fd, fd);
            for (int k = d.first_joint; k < d.first_joint + d.joint_count; ++k) {
              got.torque_Nm[k] = d.command.torque_Nm[k];
            }
            if (d.has_control) {
              got.control = d.command.control;
              control = true;
            }
          }
          ASSERT_TRUE(control);
          EXPECT_EQ(got.control, cmd.control);
          for (int k = 0; k < nj; ++k) EXPECT_DOUBLE_EQ(got.torque_Nm[k], cmd.torque_Nm[k]);
        }
      }
    }
  }
}

TEST(Command, RejectsOutOfRangeAndReservedBits) {
  Command cmd;
  std::array<CanFrame, 2> f;
  cmd.torque_Nm[3] = 30.001;
  EXPECT_FALSE(EncodeCommand(cmd, PdoLayout{7, false}, 0x10, &f));
  cmd.torque_Nm[3] = std::nan("");
  EXPECT_FALSE(EncodeCommand(cmd, PdoLayout{7, false}, 0x10, &f));
  cmd.torque_Nm[3] = 0;
  cmd.control = 0x04;
  EXPECT_FALSE(EncodeCommand(cmd, PdoLayout{7, false}, 0x10, &f));
  EXPECT_FALSE(EncodeCommand(Command{}, PdoLayout{3, false}, 0x10, &f));
  EXPECT_FALSE(EncodeCommand(Command{}, PdoLayout{8, false}, 0x10, &f));
  // Raw 30001 (0x7531) and -32768 in joint 0 are out of range on receipt.
  EXPECT_EQ(DecodeFrame(Raw(0x210, {0x31, 0x75, 0, 0, 0, 0, 0, 0}), Ctx()).error,
            FrameError::kOutOfRange);
  EXPECT_EQ(DecodeFrame(Raw(0x210, {0x00, 0x80, 0, 0, 0, 0, 0, 0}), Ctx()).error,
            FrameError::kOutOfRange);
  // Raw 30000 is fine.
  EXPECT_EQ(DecodeFrame(Raw(0x210, {0x30, 0x75, 0, 0, 0, 0, 0, 0}), Ctx()).kind,
            FrameKind::kCommandPart);
  // Control byte with reserved bits (7 joints: byte 6 of RPDO2).
  EXPECT_EQ(DecodeFrame(Raw(0x310, {0, 0, 0, 0, 0, 0, 0x04}), Ctx()).error, FrameError::kMalformed);
  EXPECT_EQ(DecodeFrame(Raw(0x310, {0, 0, 0, 0, 0, 0, 0x03}), Ctx()).kind, FrameKind::kCommandPart);
}

TEST(Command, RejectsMalformedFraming) {
  // Wrong lengths.
  EXPECT_EQ(DecodeFrame(Raw(0x210, {0, 0, 0, 0, 0, 0, 0}), Ctx()).error, FrameError::kMalformed);
  EXPECT_EQ(DecodeFrame(Raw(0x310, {0, 0, 0, 0, 0, 0, 0, 0}), Ctx()).error, FrameError::kMalformed);
  EXPECT_EQ(DecodeFrame(Raw(0x310, {0, 0, 0, 0, 0, 1}), Ctx(4)).error, FrameError::kMalformed);
  // RTR.
  EXPECT_EQ(DecodeFrame(Raw(0x210, {0, 0, 0, 0, 0, 0, 0, 0}, kFrameRtr), Ctx()).error,
            FrameError::kMalformed);
  // FD frame of the classic length 8 (FD wants 16 for 7 joints).
  EXPECT_EQ(DecodeFrame(Raw(0x210, {0, 0, 0, 0, 0, 0, 0, 0}, kFrameFd), Ctx()).error,
            FrameError::kMalformed);
  // FD with nonzero padding (4 joints: 9 bytes in a 12-byte frame).
  CanFrame fd;
  std::array<CanFrame, 2> f;
  ASSERT_TRUE(EncodeCommand(Command{}, PdoLayout{4, true}, 0x10, &f));
  fd = f[0];
  EXPECT_EQ(DecodeFrame(fd, Ctx(4)).kind, FrameKind::kCommandPart);
  fd.data[11] = 0x55;
  EXPECT_EQ(DecodeFrame(fd, Ctx(4)).error, FrameError::kMalformed);
  // PDO2 over FD does not exist.
  CanFrame fd2 = f[0];
  fd2.id = 0x310;
  EXPECT_EQ(DecodeFrame(fd2, Ctx(4)).error, FrameError::kMalformed);
}

TEST(Feedback, EveryPositionFieldAtItsLimitsAndStatusRoundTrips) {
  for (int nj = kMinJoints; nj <= kMaxJoints; ++nj) {
    for (bool fd : {false, true}) {
      for (double edge : {3.1416, -3.1416, 1e-4, 0.0}) {
        for (int j = 0; j < nj; ++j) {
          Feedback fb;
          fb.status = static_cast<std::uint16_t>(0x01FF | (0xF << kStatusSyncShift));
          for (int k = 0; k < nj; ++k) {
            fb.position_rad[k] = (k == j) ? edge : 0.1 * k;
            fb.position_valid[k] = true;
          }
          fb.position_valid[(j + 1) % nj] = false;  // one encoder-invalid marker
          const PdoLayout layout{nj, fd};
          std::array<CanFrame, 2> f;
          ASSERT_TRUE(EncodeFeedback(fb, layout, 0x10, &f));
          EXPECT_EQ(f[0].id, 0x190u);
          if (!fd) {
            EXPECT_EQ(f[1].id, 0x290u);
            EXPECT_EQ(f[1].len, 2 * nj + 2 - 8);
          }
          Feedback got;
          for (int p = 0; p < layout.FramesPerStream(); ++p) {
            const Decoded d = DecodeFrame(f[p], Ctx(nj));
            ASSERT_EQ(d.kind, FrameKind::kFeedbackPart) << static_cast<int>(d.error);
            if (d.part == 0) got.status = d.feedback.status;
            for (int k = d.first_joint; k < d.first_joint + d.joint_count; ++k) {
              got.position_rad[k] = d.feedback.position_rad[k];
              got.position_valid[k] = d.feedback.position_valid[k];
            }
          }
          EXPECT_EQ(got.status, fb.status);
          for (int k = 0; k < nj; ++k) {
            EXPECT_EQ(got.position_valid[k], fb.position_valid[k]);
            if (fb.position_valid[k]) {
              EXPECT_NEAR(got.position_rad[k], fb.position_rad[k], 1e-12);
            }
          }
        }
      }
    }
  }
}

TEST(Feedback, RejectsOutOfRangeAndReservedStatusBits) {
  // Position raw 31417 (0x7AB9) in joint 0 of TPDO1.
  EXPECT_EQ(DecodeFrame(Raw(0x190, {0, 0, 0xB9, 0x7A, 0, 0, 0, 0}), Ctx()).error,
            FrameError::kOutOfRange);
  // -32768 is the encoder-invalid marker, not an error.
  const Decoded d = DecodeFrame(Raw(0x190, {0, 0, 0x00, 0x80, 0, 0, 0, 0}), Ctx());
  ASSERT_EQ(d.kind, FrameKind::kFeedbackPart);
  EXPECT_FALSE(d.feedback.position_valid[0]);
  // Reserved status bits 9-11.
  EXPECT_EQ(DecodeFrame(Raw(0x190, {0x00, 0x02, 0, 0, 0, 0, 0, 0}), Ctx()).error,
            FrameError::kMalformed);
  Feedback fb;
  fb.status = 0x0200;
  std::array<CanFrame, 2> f;
  EXPECT_FALSE(EncodeFeedback(fb, PdoLayout{7, false}, 0x10, &f));
  fb.status = 0;
  fb.position_valid.fill(true);
  fb.position_rad[2] = 3.2;
  EXPECT_FALSE(EncodeFeedback(fb, PdoLayout{7, false}, 0x10, &f));
}

TEST(Decode, UnknownIdsAndForeignNodes) {
  EXPECT_EQ(DecodeFrame(Raw(0x123, {1, 2}), Ctx()).error, FrameError::kUnknownId);
  EXPECT_EQ(DecodeFrame(Raw(0x211, {0, 0, 0, 0, 0, 0, 0, 0}), Ctx()).error,
            FrameError::kUnknownId);  // RPDO of node 0x11
  EXPECT_EQ(DecodeFrame(Raw(0x12345, {1}, kFrameExtended), Ctx()).error, FrameError::kUnknownId);
  EXPECT_EQ(DecodeFrame(Raw(0x800, {1}), Ctx()).error, FrameError::kMalformed);
}

TEST(SimControl, RoundTripAndLimits) {
  CanFrame f;
  ASSERT_TRUE(EncodeSimControl(0x10, SimCommand::kEncoderLoss, 6, &f));
  EXPECT_EQ(f.id, kSimControlBase + 0x10);
  EXPECT_TRUE(f.flags & kFrameExtended);
  const Decoded d = DecodeFrame(f, Ctx());
  ASSERT_EQ(d.kind, FrameKind::kSimControl);
  EXPECT_EQ(d.sim_command, SimCommand::kEncoderLoss);
  EXPECT_EQ(d.sim_joint, 6);
  ASSERT_TRUE(EncodeSimControl(0x10, SimCommand::kEncoderLoss, 7, &f));
  EXPECT_EQ(DecodeFrame(f, Ctx()).error, FrameError::kOutOfRange);
  EXPECT_FALSE(EncodeSimControl(0x10, static_cast<SimCommand>(6), 0, &f));
}

TEST(Decode, ErrorFramesAreBusErrors) {
  CanFrame f;
  f.flags = kFrameError;
  f.id = kErrBusOff | kErrPassive;
  f.len = 8;
  const Decoded d = DecodeFrame(f, Ctx());
  ASSERT_EQ(d.kind, FrameKind::kBusError);
  EXPECT_EQ(d.bus_errors, kErrBusOff | kErrPassive);
}

TEST(Decode, RandomBytesNeverCrashAndNeverYieldOutOfRangeValues) {
  std::mt19937 rng(7);
  for (int i = 0; i < 20000; ++i) {
    CanFrame f;
    f.id = rng() & 0x7FF;
    if (i % 3 == 0) f.id = (i % 2 ? 0x210u : 0x190u) + (rng() % 2) * 0x100;
    f.len = static_cast<std::uint8_t>(rng() % 9);
    if (rng() % 4 == 0) {
      f.flags = kFrameFd;
      f.len = static_cast<std::uint8_t>(FdLength(static_cast<int>(rng() % 65)));
    }
    for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
    const Decoded d = DecodeFrame(f, Ctx(static_cast<int>(4 + rng() % 4)));
    if (d.kind == FrameKind::kCommandPart) {
      for (double t : d.command.torque_Nm) EXPECT_LE(std::abs(t), kTorqueMax_Nm);
    }
    if (d.kind == FrameKind::kFeedbackPart) {
      for (double p : d.feedback.position_rad) EXPECT_LE(std::abs(p), 3.1416 + 1e-12);
    }
  }
}

// ---- bus load: PROTOCOL.md section 6 ------------------------------------------------

TEST(BusLoad, ClassicWorstCaseBitsMatchTheLiterature) {
  // Davis et al. 2007: 8-byte base frame 135 bits, extended 160 bits, empty base 55.
  EXPECT_EQ(WorstCaseBits(Raw(0x100, {})).nominal_bits, 55);
  EXPECT_EQ(WorstCaseBits(Raw(0x100, {1})).nominal_bits, 65);
  EXPECT_EQ(WorstCaseBits(Raw(0x100, {1, 2})).nominal_bits, 75);
  EXPECT_EQ(WorstCaseBits(Raw(0x100, {1, 2, 3, 4, 5, 6, 7})).nominal_bits, 125);
  EXPECT_EQ(WorstCaseBits(Raw(0x100, {1, 2, 3, 4, 5, 6, 7, 8})).nominal_bits, 135);
  EXPECT_EQ(WorstCaseBits(Raw(0x100, {1, 2, 3, 4, 5, 6, 7, 8}, kFrameExtended)).nominal_bits, 160);
}

TEST(BusLoad, FdWorstCaseBits) {
  CanFrame f;
  f.flags = kFrameFd | kFrameBrs;
  f.len = 16;
  EXPECT_EQ(WorstCaseBits(f).nominal_bits, 33);
  EXPECT_EQ(WorstCaseBits(f).data_bits, 194);
  EXPECT_NEAR(FrameTime_s(f, 1e6, 5e6), 71.8e-6, 1e-12);
  f.len = 12;
  EXPECT_EQ(WorstCaseBits(f).data_bits, 154);
  f.flags = kFrameFd;  // no bit rate switch: all at the nominal rate
  f.len = 16;
  EXPECT_EQ(WorstCaseBits(f).nominal_bits, 227);
  EXPECT_EQ(WorstCaseBits(f).data_bits, 0);
}

// The frames of one cycle (SYNC, RPDOs, TPDOs, + 2 heartbeats every 10 cycles) built by
// the encoders (ProfileCycleTime_s), against the per-cycle totals computed by hand in
// PROTOCOL.md.
TEST(BusLoad, PerCycleTotalsOfProtocolMd) {
  EXPECT_NEAR(ProfileCycleTime_s(4, false), 488e-6, 1e-12);
  EXPECT_NEAR(ProfileCycleTime_s(7, false), 608e-6, 1e-12);
  EXPECT_NEAR(ProfileCycleTime_s(4, true), 205.6e-6, 1e-12);
  EXPECT_NEAR(ProfileCycleTime_s(7, true), 221.6e-6, 1e-12);
  // The requirement: 7 joints at 1 kHz on classic CAN within 70 % of 1 Mbit/s.
  EXPECT_LT(ProfileCycleTime_s(7, false) / 1e-3, 0.70);
}

}  // namespace
}  // namespace vh::haptics
