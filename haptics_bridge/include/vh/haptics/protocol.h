#pragma once
// The exoskeleton CAN profile (PROTOCOL.md) as pure encode/decode functions.
// No socket header: a CanFrame is our own plain struct; SocketCanBus converts.
// Every function here is RT-safe: noexcept, no allocation, no lock, no IO.
#include <array>
#include <cstdint>

namespace vh::haptics {

inline constexpr int kMinJoints = 4;
inline constexpr int kMaxJoints = 7;

/// Flags of a CanFrame.
enum FrameFlag : std::uint8_t {
  kFrameExtended = 1u << 0,  ///< 29-bit identifier
  kFrameFd = 1u << 1,        ///< CAN FD frame
  kFrameBrs = 1u << 2,       ///< CAN FD bit rate switch
  kFrameError = 1u << 3,     ///< error report from the controller; id holds ErrorClass bits
  kFrameRtr = 1u << 4,       ///< remote transmission request (never valid in this profile)
};

/// Error classes carried by an error frame (kFrameError set, in CanFrame::id).
enum ErrorClass : std::uint32_t {
  kErrBusOff = 1u << 0,
  kErrPassive = 1u << 1,    ///< controller reached error-passive (rx or tx)
  kErrWarning = 1u << 2,    ///< controller reached error-warning level
  kErrActive = 1u << 3,     ///< controller back to error-active
  kErrRestarted = 1u << 4,  ///< controller restarted after bus-off
  kErrOther = 1u << 5,      ///< protocol violation, lost arbitration, no ACK, ...
};

/// One CAN or CAN FD frame, independent of SocketCAN.
struct CanFrame {
  std::uint32_t id = 0;    ///< identifier without flags (11 or 29 bit), or ErrorClass bits
  std::uint8_t len = 0;    ///< payload bytes: classic 0..8, FD 0..8, 12, 16, 20, 24, 32, 48, 64
  std::uint8_t flags = 0;  ///< FrameFlag bits
  std::array<std::uint8_t, 64> data{};
};

// ---- identifiers -----------------------------------------------------------------------
inline constexpr std::uint8_t kMasterNodeId = 0x01;
inline constexpr std::uint8_t kDefaultDeviceNodeId = 0x10;
inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
inline constexpr std::uint32_t kCobEmcy = 0x080;              // + node
inline constexpr std::uint32_t kCobTpdo1 = 0x180;             // + node
inline constexpr std::uint32_t kCobTpdo2 = 0x280;             // + node
inline constexpr std::uint32_t kCobRpdo1 = 0x200;             // + node
inline constexpr std::uint32_t kCobRpdo2 = 0x300;             // + node
inline constexpr std::uint32_t kCobHeartbeat = 0x700;         // + node
inline constexpr std::uint32_t kSimControlBase = 0x1F000000;  // + node, extended id
inline constexpr std::uint8_t kSyncCounterMax = 240;

enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};

// ---- control byte and status word ------------------------------------------------------
inline constexpr std::uint8_t kControlEnable = 1u << 0;
inline constexpr std::uint8_t kControlFaultReset = 1u << 1;
inline constexpr std::uint8_t kControlValidMask = kControlEnable | kControlFaultReset;

inline constexpr std::uint16_t kStatusReady = 1u << 0;
inline constexpr std::uint16_t kStatusTorqueEnabled = 1u << 1;
inline constexpr std::uint16_t kStatusFault = 1u << 2;
inline constexpr std::uint16_t kStatusOverTemperature = 1u << 3;
inline constexpr std::uint16_t kStatusEncoderLoss = 1u << 4;
inline constexpr std::uint16_t kStatusTorqueLimited = 1u << 5;
inline constexpr std::uint16_t kStatusCommandTimeout = 1u << 6;
inline constexpr std::uint16_t kStatusMasterHeartbeatLost = 1u << 7;
inline constexpr std::uint16_t kStatusCommandRejected = 1u << 8;
inline constexpr std::uint16_t kStatusReservedMask = 0x0E00;
inline constexpr int kStatusSyncShift = 12;
/// Bits that make the device unhealthy for the bridge.
inline constexpr std::uint16_t kStatusFaultMask =
    kStatusFault | kStatusOverTemperature | kStatusEncoderLoss | kStatusMasterHeartbeatLost;

// ---- EMCY ------------------------------------------------------------------------------
inline constexpr std::uint16_t kEmcyNoError = 0x0000;
inline constexpr std::uint16_t kEmcyOverTemperature = 0x4210;
inline constexpr std::uint16_t kEmcyEncoderLoss = 0x7305;
inline constexpr std::uint16_t kEmcyHeartbeatLost = 0x8130;
inline constexpr std::uint16_t kEmcyPdoLength = 0x8210;
inline constexpr std::uint16_t kEmcyRpdoTimeout = 0x8250;
inline constexpr std::uint16_t kEmcyCommandOutOfRange = 0xFF01;
inline constexpr std::uint8_t kErrRegGeneric = 1u << 0;
inline constexpr std::uint8_t kErrRegTemperature = 1u << 3;
inline constexpr std::uint8_t kErrRegCommunication = 1u << 4;
inline constexpr std::uint8_t kErrRegManufacturer = 1u << 7;
inline constexpr std::uint8_t kEmcyNoJoint = 0xFF;

// ---- scaling ---------------------------------------------------------------------------
inline constexpr double kTorqueLsb_Nm = 0.001;
inline constexpr std::int16_t kTorqueMaxRaw = 30000;  ///< +-30 N*m
inline constexpr double kTorqueMax_Nm = kTorqueMaxRaw * kTorqueLsb_Nm;
inline constexpr double kPositionLsb_rad = 1e-4;
inline constexpr std::int16_t kPositionMaxRaw = 31416;       ///< +-pi rad (rounded up)
inline constexpr std::int16_t kPositionInvalidRaw = -32768;  ///< encoder invalid marker

// ---- sim control -----------------------------------------------------------------------
enum class SimCommand : std::uint8_t {
  kClearFaults = 0,
  kOverTemperature = 1,
  kEncoderLoss = 2,
  kStopHeartbeat = 3,
  kResumeHeartbeat = 4,
  kSilent = 5,
};

// ---- messages --------------------------------------------------------------------------

/// PDO layout: number of joints (4..7) and whether PDOs are CAN FD frames.
struct PdoLayout {
  int num_joints = kMaxJoints;
  bool fd = false;
  int CommandBytes() const noexcept { return 2 * num_joints + 1; }
  int FeedbackBytes() const noexcept { return 2 * num_joints + 2; }
  /// Frames per stream: 2 on classic CAN (4..7 joints), 1 on FD.
  int FramesPerStream() const noexcept { return fd ? 1 : 2; }
};

/// Bridge -> device, one cycle.
struct Command {
  std::array<double, kMaxJoints> torque_Nm{};
  std::uint8_t control = 0;  ///< kControl* bits
};

/// Device -> bridge, one cycle.
struct Feedback {
  std::uint16_t status = 0;
  std::array<double, kMaxJoints> position_rad{};
  std::array<bool, kMaxJoints> position_valid{};  ///< false: encoder invalid marker
};

struct Emcy {
  std::uint16_t code = 0;
  std::uint8_t error_register = 0;
  std::uint8_t joint = kEmcyNoJoint;
  std::int16_t value = 0;
};

/// Why a frame was rejected (or kOk).
enum class FrameError : std::uint8_t { kOk, kMalformed, kUnknownId, kOutOfRange };

/// What a received frame is, after DecodeFrame().
enum class FrameKind : std::uint8_t {
  kInvalid,  ///< see FrameError
  kNmt,
  kSync,
  kHeartbeat,
  kEmcy,
  kCommandPart,   ///< RPDO1/RPDO2 of the device node
  kFeedbackPart,  ///< TPDO1/TPDO2 of the device node
  kSimControl,
  kBusError,  ///< controller error report
};

/// A decoded frame. Only the fields of `kind` are meaningful.
struct Decoded {
  FrameKind kind = FrameKind::kInvalid;
  FrameError error = FrameError::kOk;
  std::uint8_t node = 0;  ///< heartbeat/EMCY source, NMT target, sim target
  NmtCommand nmt_command{};
  NmtState nmt_state{};
  std::uint8_t sync_counter = 0;
  Emcy emcy{};
  int part = 0;                          ///< 0: PDO1, 1: PDO2
  bool fd = false;                       ///< PDO arrived as CAN FD
  Command command{};                     ///< joints of this part filled; control if last part
  Feedback feedback{};                   ///< joints of this part filled; status if part 0
  int first_joint = 0, joint_count = 0;  ///< joints carried by this part
  bool has_control = false;              ///< command part carries the control byte
  SimCommand sim_command{};
  std::uint8_t sim_joint = 0;
  std::uint32_t bus_errors = 0;  ///< ErrorClass bits
};

/// Which frames a decoder accepts.
struct DecodeContext {
  std::uint8_t device_node = kDefaultDeviceNodeId;
  int num_joints = kMaxJoints;
};

/// Decodes any frame of the profile. Unknown identifiers give kUnknownId, wrong length,
/// flags, padding or reserved bits kMalformed, raw values outside the ranges of
/// PROTOCOL.md section 4 kOutOfRange. RT-safe.
Decoded DecodeFrame(const CanFrame& frame, const DecodeContext& ctx) noexcept;

/// Encoders. Return false (and write nothing useful) for an argument outside the profile:
/// node 0 or > 127, a non-finite value or one beyond the encodable range. RT-safe.
bool EncodeNmt(NmtCommand cmd, std::uint8_t node, CanFrame* out) noexcept;
bool EncodeSync(std::uint8_t counter, CanFrame* out) noexcept;
bool EncodeHeartbeat(std::uint8_t node, NmtState state, CanFrame* out) noexcept;
bool EncodeEmcy(std::uint8_t node, const Emcy& emcy, CanFrame* out) noexcept;
bool EncodeSimControl(std::uint8_t node, SimCommand cmd, std::uint8_t joint,
                      CanFrame* out) noexcept;
/// Writes layout.FramesPerStream() frames into out[0..]. Torques beyond +-kTorqueMax_Nm,
/// non-finite values or reserved control bits fail.
bool EncodeCommand(const Command& cmd, const PdoLayout& layout, std::uint8_t node,
                   std::array<CanFrame, 2>* out) noexcept;
/// Positions beyond +-kPositionMaxRaw or non-finite fail; an invalid position_valid entry
/// is sent as the encoder-invalid marker.
bool EncodeFeedback(const Feedback& fb, const PdoLayout& layout, std::uint8_t node,
                    std::array<CanFrame, 2>* out) noexcept;

/// Next valid CAN FD payload length >= bytes (bytes <= 64).
int FdLength(int bytes) noexcept;
/// Torque/position <-> raw with round-to-nearest; false if out of the valid raw range.
bool TorqueToRaw(double torque_Nm, std::int16_t* raw) noexcept;
bool PositionToRaw(double position_rad, std::int16_t* raw) noexcept;

// ---- bus load --------------------------------------------------------------------------

/// Worst-case bit times of a frame (stuffing included), PROTOCOL.md section 6.
/// Classic base format: 47 + 8d + floor((33 + 8d)/4). Extended ids add 20 bits
/// (+ their stuffing). FD: nominal part in arbitration bits, data part at the data rate.
struct FrameBits {
  int nominal_bits = 0;  ///< at the arbitration bit rate
  int data_bits = 0;     ///< at the data bit rate (FD with BRS only; else 0)
};
FrameBits WorstCaseBits(const CanFrame& frame) noexcept;
/// Bus time of one frame [s] at the given bit rates (data_rate used only for FD + BRS).
double FrameTime_s(const CanFrame& frame, double nominal_bit_rate, double data_bit_rate) noexcept;
/// Worst-case bus time of one 1 kHz cycle of the profile [s] at 1 Mbit/s (5 Mbit/s data
/// phase for FD), as PROTOCOL.md section 6 counts it: SYNC, the command and feedback PDOs
/// of nj joints as the encoders build them, and two heartbeats every 10 cycles.
double ProfileCycleTime_s(int nj, bool fd) noexcept;

}  // namespace vh::haptics
