#pragma once
//! The host side of one finger's serial link (host only; docs/protocol.md is the protocol): a
//! termios port in raw mode, a reader thread that decodes telemetry into the finger's
//! FingerReport (protocol::report_from_telemetry, with the kinematics of the hand
//! description), request/reply matching by sequence number with timeouts and re-sends, a
//! heartbeat that feeds the MCU's watchdog, recording with the serial backend's columns, and
//! the trajectory feeder that streams a path of any length through the MCU's 8-slot ring.
//! Nothing blocks without a bound: every wait has a timeout, and a vanished device (EIO,
//! hang-up) wakes every waiter with kDisconnected.
//!
//! Re-sends (LinkOptions::retries): within a request's timeout, a command whose answer has not
//! come is sent again, with the same seq, after a retransmission timeout estimated from the
//! round trips (srtt + 4 rttvar, at least 10 ms, at most an even share timeout / (retries +
//! 1)): about every 10 ms on a link with a 1 ms round trip. The device answers a
//! repeat of a seq it applied without applying it again (its window of the last 32 applied
//! seqs, docs/protocol.md), so every command is safe to re-send: a trajectory segment, a
//! trigger or a start included. The feeder re-sends its one append in flight the same way.
//!
//! Lost answers: telemetry carries the seq of the last command the device applied (ack_seq),
//! so a command whose Ack was lost but whose seq telemetry shows is known to be applied and
//! succeeds. A command neither answered nor seen in telemetry within the timeout fails with
//! kTimeout and a message that says it may still have been applied (the command may have
//! arrived and only its answer been lost, with the telemetry that would show it).
//!
//! A lost finger: once telemetry is running, a device that sends none for longer than
//! stale_after() (the watchdog period, control.watchdog_timeout, or three telemetry periods if
//! longer) is kSilent, and so is every wait on it; a hang-up or an I/O error is kDisconnected.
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
#include "qdd/report.hpp"
#include "record/recorder.hpp"

namespace qdd::serial {

//! Outcome of a link call.
enum class LinkStatus : std::uint8_t {
  kOk = 0,
  kOpenFailed,       //!< the port could not be opened or configured
  kDisconnected,     //!< the device vanished (hang-up, I/O error) or the link is closed
  kTimeout,          //!< no answer within the timeout
  kVersionMismatch,  //!< the device speaks another protocol version
  kRefused,          //!< the device answered with a refusal (see the status returned)
  kBadReply,         //!< an answer of the wrong type or length
  kSilent,           //!< telemetry stopped for longer than stale_after(): the finger is lost
};

//! A human name for a LinkStatus; never null.
const char* link_status_name(LinkStatus s);

//! Telemetry rate meaning "every impedance tick" (follows control.impedance_rate).
constexpr double kTelemetryEveryTick = -1.0;

//! Telemetry frames per second a line of baud bits/s carries with these columns: the frames
//! may take at most 80 % of the line (the rest is for replies). 921600 baud carries 1038 Hz of
//! the default columns' 71-byte frames, 933 Hz with iq_ref and u_q added.
double telemetry_capacity(double baud, std::uint32_t columns = protocol::kDefaultTelemetryColumns);
//! The telemetry rate (Hz) "every tick" asks for at an impedance rate (Hz) over a line of baud
//! bits/s with these columns: the impedance rate divided by the smallest whole n for which the
//! frames fit telemetry_capacity(): every tick at 1 kHz and 921600 baud with the default
//! columns, every second tick at 2 kHz or at 460800 baud.
double telemetry_rate_for(double impedance_rate, double baud,
                          std::uint32_t columns = protocol::kDefaultTelemetryColumns);

//! True for the bit rates the port can be set to (termios): 9600, 19200, 38400, 57600,
//! 115200, 230400, 460800, 500000, 921600, 1000000, 2000000.
bool baud_supported(double baud);
//! The supported rates as one line of text, for error messages.
const char* supported_bauds();

//! The limits of LinkOptions (the link clamps to them; the bindings refuse beyond them and
//! quote them).
constexpr int kMaxRetries = 50;        //!< re-sends of one command
constexpr double kMaxTimeout = 60.0;   //!< s: longer than any answer a live finger takes
constexpr double kMinHeartbeat = 1e-3; //!< s: the shortest ping period (0 turns it off)
//! Pings per watchdog period at least, so that one lost ping never trips the watchdog.
constexpr double kHeartbeatsPerWatchdog = 2.0;

//! True when `heartbeat` (s) is 0 (off) or feeds a watchdog of `watchdog_timeout` (s) often
//! enough: kMinHeartbeat to watchdog_timeout / kHeartbeatsPerWatchdog.
inline bool heartbeat_fits(double heartbeat, double watchdog_timeout) {
  return heartbeat == 0.0 ||
         (heartbeat >= kMinHeartbeat && heartbeat <= watchdog_timeout / kHeartbeatsPerWatchdog);
}

//! Link settings.
struct LinkOptions {
  double baud = 921600;            //!< bits/s (the pty ignores it; a USB-UART bridge does not)
  double timeout = 0.5;            //!< bound on one request, re-sends included (s)
  double heartbeat = 0.02;         //!< ping period (s; 10 per 0.2 s watchdog period); 0 disables
  //! Telemetry (Hz); kTelemetryEveryTick: every impedance tick when the line carries it, else
  //! every n-th tick for the smallest n that fits (telemetry_rate_for), re-requested after an
  //! applied SetParam of control.impedance_rate; 0: off.
  double telemetry_rate = kTelemetryEveryTick;
  //! Telemetry columns (protocol::TelemetryColumn bits); the rest are absent over this link.
  std::uint32_t telemetry_columns = protocol::kDefaultTelemetryColumns;
  int retries = 10;                //!< re-sends of a command within the timeout (0..kMaxRetries)
  std::uint32_t session_id = 0;    //!< 0: derived from the clock
};

//! The finger as the latest telemetry frame shows it.
struct FingerSample {
  FingerReport report{};      //!< rebuilt from telemetry (report_from_telemetry)
  double device_time = 0;     //!< device clock unwrapped (s)
  double host_time = 0;       //!< steady clock at receipt (s)
  std::uint16_t seq = 0;      //!< telemetry frame sequence number
  std::uint16_t ack_seq = 0;  //!< seq of the last command the device applied
  std::uint16_t rx_ok = 0;    //!< device's count of valid frames received (wraps)
  std::uint16_t rx_bad = 0;   //!< device's count of rejected frames (wraps)
  std::uint32_t columns = 0;  //!< telemetry columns the frame carried (its layout's)
};

//! Link statistics (host side).
struct LinkStats {
  std::uint64_t bytes_rx = 0;           //!< bytes read from the port
  std::uint64_t bytes_tx = 0;           //!< bytes written
  std::uint64_t frames_rx = 0;          //!< valid frames decoded
  std::uint64_t bad_frames = 0;         //!< framing or CRC failures
  std::uint64_t telemetry = 0;          //!< telemetry frames decoded
  std::uint64_t telemetry_lost = 0;     //!< gaps in the telemetry sequence numbers
  std::uint64_t commands = 0;           //!< command frames sent (re-sends included)
  std::uint64_t resends = 0;            //!< of which re-sends after a timeout
  std::uint64_t unmatched_replies = 0;  //!< replies nobody waited for (feeder acks included)
  std::uint64_t feed_sent = 0;          //!< TrajAppend frames the feeder streamed
  std::uint64_t feed_refused = 0;       //!< of which the device refused
  std::uint64_t feed_underruns = 0;     //!< the ring stopped with segments still queued
  std::uint64_t telemetry_unknown_layout = 0;  //!< frames of a layout this client never asked for
};

//! The client of one finger.
class FingerLink {
 public:
  FingerLink() = default;
  FingerLink(const FingerLink&) = delete;
  FingerLink& operator=(const FingerLink&) = delete;
  ~FingerLink() { close(); }

  //! Opens the port, starts the reader, handshakes (protocol version check) and requests the
  //! telemetry rate, each sent up to 8 times within 2 x options.timeout (so a silent device
  //! fails after 4 x options.timeout, and a line that loses a third of the frames still
  //! connects). `config` gives the kinematics telemetry is rebuilt with (replace
  //! it with set_config()). On failure everything is closed again and *error says why.
  LinkStatus open(const std::string& port, const LinkOptions& options,
                  const HandConfig<float>& config, std::string* error);
  //! Sends idle (best effort), stops the reader and closes the port. Safe to call twice.
  void close();
  //! True between a successful open() and close()/disconnection.
  bool connected() const { return fd_ >= 0 && !disconnected_.load(); }
  //! kOk while the finger is there: kDisconnected after a hang-up, an I/O error or close();
  //! kSilent when telemetry is on and none arrived for longer than stale_after(). *why (if
  //! given) says what happened, in a sentence.
  LinkStatus alive(std::string* why) const;
  //! How long telemetry may pause before the finger counts as lost (s): the watchdog period
  //! (control.watchdog_timeout), or three telemetry periods if that is longer.
  double stale_after() const;
  //! The telemetry rate the device was asked for (Hz; 0: off).
  double telemetry_rate() const;
  //! The telemetry columns the device was asked for.
  std::uint32_t telemetry_columns() const;
  //! Asks the device for telemetry at rate Hz (kTelemetryEveryTick: every tick if the line
  //! carries it, else every n-th tick; 0: off) with these columns. An explicit rate the line
  //! cannot carry is refused here (kRefused, kOutOfRange, nothing sent), and so are columns
  //! that do not exist. Recordings started after it hold the columns these carry.
  LinkStatus set_telemetry(double rate, std::uint32_t columns, Status* device_status,
                           std::string* error);

  //! The device's handshake answer.
  const protocol::HelloReply& device() const { return device_; }
  //! The hand description telemetry is rebuilt with (transmission + make_finger); kept in
  //! step with every SetParam the device applies through param().
  Status set_config(const HandConfig<float>& config);
  //! The description in use here.
  HandConfig<float> config() const;

  //! One request: sends it, waits for its Ack/Error/ParamValue/Pong/HelloReply (matched by
  //! seq), re-sends it while no answer came (see the file comment). kRefused with
  //! *device_status when the device declined (Ack with a status, or Error). *reply
  //! (optional) gets the answer, *seq (optional) the seq that was answered.
  LinkStatus request(protocol::MsgType type, const std::uint8_t* payload, std::size_t n,
                     protocol::Frame* reply, Status* device_status, std::string* error,
                     std::uint16_t* seq = nullptr, double timeout = -1);
  //! A typed request.
  template <class Msg>
  LinkStatus request_msg(protocol::MsgType type, const Msg& msg, protocol::Frame* reply,
                         Status* device_status, std::string* error,
                         std::uint16_t* seq = nullptr) {
    std::uint8_t payload[protocol::kMaxPayload];
    protocol::Writer w(payload, sizeof(payload));
    msg.encode(w);
    return request(type, payload, w.size(), reply, device_status, error, seq);
  }
  //! GetParam (set false) or SetParam of register reg; *value in: the value to write, out:
  //! what the device holds. An applied SetParam updates config() (and the kinematics), and
  //! one of control.impedance_rate re-requests an every-tick telemetry rate.
  LinkStatus param(bool set, std::uint16_t reg, float* value, Status* device_status,
                   std::string* error);

  //! Plays a path on the MCU's ring: TrajClear, appends what the ring takes, TrajStart, and
  //! queues the rest for the feeder, which streams it from the reader thread as the
  //! telemetry's trajectory_free shows room (segments in flight counted). A looping path must
  //! fit the ring (kRefused with kBufferTooSmall otherwise, nothing sent). *failed_segment
  //! names the segment a refusal was about (-1: the start or the clear).
  LinkStatus follow(const std::vector<protocol::TrajSegmentMsg>& path,
                    const protocol::TrajStartMsg& start, Status* device_status,
                    std::string* error, int* failed_segment);
  //! Segments still queued on the host (not yet sent to the ring).
  std::size_t feed_queued() const;

  //! Processes bytes as if read from the port: what the reader thread does with every read
  //! (framing, replies matched to requests, telemetry, the feeder). Public for the fuzzer,
  //! which feeds a link that was never opened (its writes then fail harmlessly).
  void ingest(const std::uint8_t* data, std::size_t n);

  //! Writes raw bytes to the port (fault-injection tests: garbage, truncated frames).
  bool write_raw(const std::uint8_t* data, std::size_t n);

  //! Latest telemetry; false if none arrived yet.
  bool latest(FingerSample* out) const;
  //! Waits until the device clock reaches device_time (s). kTimeout, kDisconnected or kSilent
  //! (no telemetry for stale_after(), checked every 10 ms) otherwise.
  LinkStatus wait_device_time(double device_time, double timeout);
  //! Waits for telemetry whose ack_seq reached seq (the command is in effect).
  LinkStatus wait_ack_seq(std::uint16_t seq, double timeout, FingerSample* out);
  //! Waits for telemetry showing the last command this client had applied (its Ack ok, or
  //! an applied SetParam): after it, latest() reflects every command sent before the call.
  //! kOk at once when none was applied yet.
  LinkStatus wait_applied(double timeout, FingerSample* out);
  //! Sequence number the next request will use.
  std::uint16_t next_seq() const;

  //! Clears and starts the recorder (one row per telemetry frame, time = device time).
  void start_recording();
  //! Stops it and returns what was recorded.
  record::FingerRecorder stop_recording();
  //! The first min(max_rows, recorded_rows()) rows since the last take (or start), under the
  //! lock, and recording goes on: no telemetry frame falls between two takes (streaming).
  record::FingerRecorder take_recording(std::size_t max_rows);
  std::size_t recorded_rows() const;  //!< rows the recorder holds now
  LinkStats stats() const;                        //!< counters
  //! Enables or disables the heartbeat (tests stop it to trip the watchdog).
  void set_heartbeat(bool on) { heartbeat_on_.store(on); }

 private:
  // open() in steps: the port (termios, lock, self-pipe), the session's state, the reader
  // thread, the handshake.
  LinkStatus open_port(const std::string& port, std::string* error);
  void reset_session();
  bool start_reader(const std::string& port, std::string* error);
  LinkStatus handshake(const std::string& port, std::string* error);
  void reader_loop();
  void on_frame(const protocol::Frame& f, bool can_feed, std::vector<protocol::Frame>* out);
  void on_telemetry(const protocol::Frame& f, bool can_feed, std::vector<protocol::Frame>* out);
  void feed(const protocol::Telemetry& t, bool can_feed, std::vector<protocol::Frame>* out);
  bool write_locked(const protocol::Frame& f);  // write_mutex_ held
  bool write_frame(const protocol::Frame& f);
  void mark_disconnected();
  LinkStatus request_sends(protocol::MsgType type, const std::uint8_t* payload, std::size_t n,
                           protocol::Frame* reply, Status* device_status, std::string* error,
                           std::uint16_t* seq, double timeout, int sends);
  // One request on its way (request_sends): its frame, its seq once taken, what came back.
  struct Exchange {
    protocol::Frame frame{};
    std::vector<std::uint16_t> seqs;  // the request's seq once it is taken
    protocol::Frame got{};
    bool answered = false, applied = false;
    std::uint16_t applied_seq = 0;
  };
  void exchange(protocol::MsgType type, double timeout, int sends,
                std::unique_lock<std::mutex>& lock, Exchange* x);
  void forget_seqs(const std::vector<std::uint16_t>& seqs);                    // mutex_ held
  bool take_reply(const std::vector<std::uint16_t>& seqs, protocol::Frame* out);  // mutex_ held
  bool seen_applied(protocol::MsgType type, const std::vector<std::uint16_t>& seqs,
                    std::uint16_t* which) const;  // mutex_ held
  void add_rtt_sample(double rtt);                // mutex_ held
  LinkStatus read_answer(protocol::MsgType type, const protocol::Frame& got,
                         Status* device_status, std::string* error);
  // Waits on cv_ until pred() or the deadline; kSilent/kDisconnected when the finger is lost
  // meanwhile (mutex_ held through lock).
  template <class Pred>
  LinkStatus wait_for(std::unique_lock<std::mutex>& lock, double timeout, Pred pred);
  LinkStatus alive_locked(std::string* why) const;  // mutex_ held
  std::uint16_t take_seq();  // mutex_ held
  LinkStatus subscribe(double rate, std::uint32_t columns, int sends, Status* device_status,
                       std::string* error);

  int fd_ = -1;
  int wake_[2] = {-1, -1};  // self-pipe that stops the reader
  LinkOptions options_{};
  std::thread reader_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> disconnected_{false};
  std::atomic<bool> heartbeat_on_{true};
  // Lock order: write_mutex_ before mutex_. Seqs are taken under both, so frames leave in
  // seq order (the device's ack_seq then only moves forward).
  std::mutex write_mutex_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  protocol::FrameReader frame_reader_;   // the reader thread's (or ingest()'s) framing state
  std::vector<protocol::Frame> ingest_out_;  // feeder frames to send after an ingest
  std::deque<protocol::Frame> replies_;
  std::vector<std::uint16_t> waiting_;
  std::vector<std::uint16_t> applied_seen_;  // waited-for seqs telemetry showed applied
  double telemetry_hz_ = 0;                  // the rate the device was asked for
  double telemetry_asked_ = kTelemetryEveryTick;  // what the caller asked for (Hz or every tick)
  std::uint32_t telemetry_columns_ = protocol::kDefaultTelemetryColumns;  // asked for
  std::uint8_t layout_ = 0;                  // tag of the latest subscription
  std::uint32_t layout_columns_[256] = {};   // columns by layout tag (frames still in flight)
  bool layout_known_[256] = {};
  double srtt_ = 0, rttvar_ = 0;             // request round trip estimate (s)
  bool have_rtt_ = false;
  double opened_at_ = 0;                     // steady clock at open (s)
  FingerSample latest_{};
  bool have_latest_ = false;
  record::FingerRecorder recorder_{record::kSerial};
  std::uint32_t telemetry_count_ = 0;  // telemetry frames since open, by their seq (report.tick)
  LinkStats stats_{};
  std::uint32_t last_time_us_ = 0;
  std::uint64_t time_wraps_ = 0;
  std::uint16_t last_tel_seq_ = 0;
  std::uint16_t seq_ = 1;
  std::uint16_t last_applied_ = 0;  // seq of the last request the device applied
  bool applied_any_ = false;
  protocol::HelloReply device_{};
  HandConfig<float> config_{};
  Transmission<float> transmission_{};
  Finger2R<float> finger_{};
  // The feeder (under mutex_): segments not yet sent, appends sent but not yet reflected in
  // telemetry (their seqs), and the TrajStart seq that telemetry must pass before its
  // trajectory flag means anything.
  std::deque<protocol::TrajSegmentMsg> feed_queue_;
  protocol::TrajSegmentMsg feed_segment_{};  // the append in flight, and its frame
  protocol::Frame feed_frame_{};
  double feed_sent_at_ = 0;
  bool feed_pending_ = false;
  std::uint16_t feed_start_seq_ = 0;
  bool feeding_ = false;
  std::atomic<double> last_tx_{0};
};

//! Steady clock (s).
double now_seconds();

//! Stops both fingers' recordings for a hand recording, which pairs their rows in arrival
//! order: first waits (at most three telemetry periods of the slower link, within 5-100 ms)
//! until both hold as many rows, since a finger one frame behind the other would cut the
//! other's last rows off (a fault seen in them, say). out[0] left, out[1] right.
void stop_recordings(FingerLink& left, FingerLink& right, record::FingerRecorder out[2]);

}  // namespace qdd::serial
