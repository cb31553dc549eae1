#pragma once
//! The host side of one finger's serial link (host only): a termios port in raw mode, a reader
//! thread that decodes frames into a latest-state buffer, request/reply matching by sequence
//! number with timeouts, a heartbeat that feeds the MCU's watchdog, and recording of the
//! telemetry stream. Nothing blocks without a bound: every wait has a timeout, and a vanished
//! device (EIO/hang-up) wakes every waiter with kDisconnected.
//!
//! No exceptions here (the bindings turn statuses into Python exceptions); errors come back as
//! a LinkStatus plus a sentence.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "qdd/core.hpp"
#include "qdd/protocol.hpp"

namespace qdd::serial {

//! Outcome of a link call.
enum class LinkStatus : std::uint8_t {
  kOk = 0,
  kOpenFailed,       //!< the port could not be opened or configured
  kDisconnected,     //!< the device vanished (hang-up, I/O error) or the link is closed
  kTimeout,          //!< no answer within the timeout
  kVersionMismatch,  //!< the device speaks another protocol version
  kRefused,          //!< the device answered with an error status (see device_status)
  kBadReply,         //!< an answer of the wrong type or length
};

//! A human name for a LinkStatus; never null.
const char* link_status_name(LinkStatus s);

//! Link settings.
struct LinkOptions {
  double baud = 921600;            //!< bits/s (the pty ignores it; a USB-UART bridge does not)
  double timeout = 0.5;            //!< reply timeout (s)
  double heartbeat = 0.05;         //!< ping period (s); <= 0 disables (the watchdog will trip)
  double telemetry_rate = 1000;    //!< requested telemetry rate (Hz)
  std::uint32_t session_id = 0;    //!< 0: derived from the clock
};

//! One received telemetry frame with the host's receive time and derived velocities.
struct TelemetrySample {
  protocol::Telemetry t{};      //!< as sent
  std::uint16_t seq = 0;        //!< frame sequence number
  double device_time = 0;       //!< device clock unwrapped (s)
  double host_time = 0;         //!< steady clock at receipt (s)
  Vec2<double> theta{0, 0};      //!< G q (rad)
  Vec2<double> x{0, 0};          //!< fk(theta) (m)
  Vec2<double> theta_dot{0, 0};  //!< G q_dot (rad/s)
  Vec2<double> x_dot{0, 0};      //!< J(theta) theta_dot (m/s)
  Vec2<double> desired{0, 0};    //!< setpoint of the last command sent (theta_d or x_d)
  std::uint8_t desired_kind = 0;  //!< 0 none/idle, 1 joint (theta_d), 2 Cartesian (x_d)
};

//! Link statistics (host side).
struct LinkStats {
  std::uint64_t bytes_rx = 0;           //!< bytes read from the port
  std::uint64_t bytes_tx = 0;           //!< bytes written
  std::uint64_t frames_rx = 0;          //!< valid frames decoded
  std::uint64_t bad_frames = 0;         //!< framing or CRC failures
  std::uint64_t telemetry = 0;          //!< telemetry frames decoded
  std::uint64_t telemetry_lost = 0;     //!< gaps in the telemetry sequence numbers
  std::uint64_t commands = 0;           //!< command frames sent
  std::uint64_t unmatched_replies = 0;  //!< replies nobody waited for
};

//! The client of one finger.
class FingerLink {
 public:
  FingerLink() = default;
  FingerLink(const FingerLink&) = delete;
  FingerLink& operator=(const FingerLink&) = delete;
  ~FingerLink() { close(); }

  //! Opens the port, starts the reader, handshakes (protocol version check) and requests the
  //! telemetry rate, each sent up to 3 times on a timeout (so a silent device fails after
  //! 3 x options.timeout). On failure everything is closed again and *error says why.
  LinkStatus open(const std::string& port, const LinkOptions& options, std::string* error);
  //! Sends idle (best effort), stops the reader and closes the port. Safe to call twice.
  void close();
  //! True between a successful open() and close()/disconnection.
  bool connected() const { return fd_ >= 0 && !disconnected_.load(); }

  //! The device's handshake answer.
  const protocol::HelloReply& device() const { return device_; }
  //! Kinematics used to derive theta_dot and x_dot from telemetry.
  void set_kinematics(const Transmission<double>& tr, const Finger2R<double>& finger);

  //! Sends a command and waits for its Ack/Error/ParamValue/Pong (matched by seq). kRefused
  //! with *device_status set when the device declined. *reply (optional) gets the answer.
  LinkStatus request(protocol::MsgType type, const std::uint8_t* payload, std::size_t n,
                     protocol::Frame* reply, Status* device_status, std::string* error,
                     double timeout = -1);
  //! A typed request.
  template <class Msg>
  LinkStatus request_msg(protocol::MsgType type, const Msg& msg, protocol::Frame* reply,
                         Status* device_status, std::string* error) {
    std::uint8_t payload[protocol::kMaxPayload];
    protocol::Writer w(payload, sizeof(payload));
    msg.encode(w);
    return request(type, payload, w.size(), reply, device_status, error);
  }
  //! Writes raw bytes to the port (fault-injection tests: garbage, truncated frames).
  bool write_raw(const std::uint8_t* data, std::size_t n);
  //! Remembers the setpoint of the last motion command (recorded as "desired").
  void note_desired(std::uint8_t kind, const Vec2<double>& value);

  //! Latest telemetry; false if none arrived yet.
  bool latest(TelemetrySample* out) const;
  //! Waits until the device clock reaches device_time (s). kTimeout / kDisconnected otherwise.
  LinkStatus wait_device_time(double device_time, double timeout);
  //! Waits for telemetry whose ack_seq reached seq (the command is in effect).
  LinkStatus wait_ack_seq(std::uint16_t seq, double timeout, TelemetrySample* out);
  //! Sequence number the next request will use.
  std::uint16_t next_seq() const { return seq_; }

  void start_recording();                        //!< clears and starts the buffer
  std::vector<TelemetrySample> stop_recording();  //!< returns what was recorded
  LinkStats stats() const;                        //!< counters
  //! Enables or disables the heartbeat (tests stop it to trip the watchdog).
  void set_heartbeat(bool on) { heartbeat_on_.store(on); }

 private:
  void reader_loop();
  void on_frame(const protocol::Frame& f);
  bool write_frame(const protocol::Frame& f);
  void mark_disconnected();

  int fd_ = -1;
  int wake_[2] = {-1, -1};  // self-pipe that stops the reader
  LinkOptions options_{};
  std::thread reader_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> disconnected_{false};
  std::atomic<bool> heartbeat_on_{true};
  std::mutex write_mutex_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<protocol::Frame> replies_;
  std::vector<std::uint16_t> waiting_;
  TelemetrySample latest_{};
  bool have_latest_ = false;
  bool recording_ = false;
  std::vector<TelemetrySample> record_;
  LinkStats stats_{};
  std::uint32_t last_time_us_ = 0;
  std::uint64_t time_wraps_ = 0;
  std::uint16_t last_tel_seq_ = 0;
  std::uint16_t seq_ = 1;
  std::uint8_t desired_kind_ = 0;
  Vec2<double> desired_{0, 0};
  protocol::HelloReply device_{};
  Transmission<double> transmission_{};
  Finger2R<double> finger_{};
  std::atomic<double> last_tx_{0};
};

//! Steady clock (s).
double now_seconds();

}  // namespace qdd::serial
