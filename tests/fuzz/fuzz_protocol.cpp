// libFuzzer target: the frame decoder and the firmware's command handler.
// Input byte 0 picks the mode:
//   even: the rest is a raw byte stream fed to FingerApp::receive() after a valid handshake
//         (framing, COBS, CRC, resynchronisation, then whatever frames survive);
//   odd:  the rest is (type, seq_lo, seq_hi, payload...) wrapped into a valid frame, so that
//         arbitrary payloads reach the command handler past the CRC.
// Between chunks the control loop ticks, so commands also act on the controller. Everything
// the app sends must be whole, valid frames; its telemetry frames must have the length of
// the columns it streamed (SetTelemetry) and decode with them.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "finger_app.hpp"
#include "qdd/protocol.hpp"

namespace {

namespace p = qdd::protocol;

class NullHal : public qdd::firmware::Hal {
 public:
  std::uint32_t now = 0;
  std::uint32_t micros() override { return now; }
  void read_sensors(qdd::FingerSensors<float>* s) override {
    s->encoder_raw[0] = (now / 7) % 16384;
    s->encoder_raw[1] = (now / 11) % 16384;
    s->currents[0] = {0.1f, -0.05f, -0.05f};
    s->currents[1] = {0.0f, 0.02f, -0.02f};
  }
  void write_duties(const qdd::FingerDuties<float>& d) override {
    for (const auto& m : d.motor)
      if (!(m.a >= 0.0f && m.a <= 1.0f && m.b >= 0.0f && m.b <= 1.0f && m.c >= 0.0f &&
            m.c <= 1.0f))
        __builtin_trap();  // duties must stay finite and in [0, 1] whatever arrives
  }
  std::size_t serial_read(std::uint8_t*, std::size_t) override { return 0; }
  std::size_t serial_write(const std::uint8_t* buf, std::size_t n) override {
    // Every reply must itself be a well-formed stream: decode it. A telemetry frame holds
    // exactly the columns the app streamed at some tick of this input and decodes with them.
    p::Frame f;
    qdd::Status e = qdd::Status::kOk;
    for (std::size_t i = 0; i < n; ++i) {
      const auto r = out.push(buf[i], &f, &e);
      if (r == p::FrameReader::Result::kError) __builtin_trap();
      if (r != p::FrameReader::Result::kFrame || f.type != p::MsgType::kTelemetry) continue;
      bool fits = streamed_full;
      for (std::size_t c = 0; c < streamed_n && !fits; ++c) {
        p::Telemetry t;
        t.columns = streamed[c];
        fits = f.length == p::telemetry_payload_size(streamed[c]) && p::unpack(f, &t) &&
               t.layout == f.payload[10];
      }
      if (!fits) __builtin_trap();
    }
    return n;
  }
  // The distinct column sets the app held at a tick (past 64 of them nothing is checked).
  void streaming(std::uint32_t columns) {
    for (std::size_t c = 0; c < streamed_n; ++c)
      if (streamed[c] == columns) return;
    if (streamed_n < 64)
      streamed[streamed_n++] = columns;
    else
      streamed_full = true;
  }
  void reset() {
    out.reset();
    streamed_n = 0;
    streamed_full = false;
  }
  p::FrameReader out;
  std::uint32_t streamed[64] = {};
  std::size_t streamed_n = 0;
  bool streamed_full = false;
};

void tick(NullHal& hal, qdd::firmware::FingerApp& app) {
  hal.now += 200;
  hal.streaming(app.telemetry_columns());
  app.foc_tick();
}

void feed_frame(qdd::firmware::FingerApp& app, p::MsgType type, std::uint16_t seq,
                const std::uint8_t* payload, std::size_t n) {
  p::Frame f;
  if (p::make_frame(type, seq, payload, n > p::kMaxPayload ? p::kMaxPayload : n, &f) !=
      qdd::Status::kOk)
    __builtin_trap();
  std::uint8_t wire[p::kMaxWire];
  std::size_t len = 0;
  if (p::encode_frame(f, wire, sizeof(wire), &len) != qdd::Status::kOk) __builtin_trap();
  // The decoder must return exactly what was encoded.
  p::Frame g;
  if (p::decode_frame(wire + 1, len - 2, &g) != qdd::Status::kOk || g.length != f.length ||
      g.seq != f.seq || std::memcmp(g.payload, f.payload, f.length) != 0)
    __builtin_trap();
  app.receive(wire, len);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static NullHal hal;
  static qdd::firmware::FingerApp app;
  if (size == 0) return 0;
  hal.now = 0;
  hal.reset();
  if (app.init(&hal, qdd::HandConfig<float>{}, 0) != qdd::Status::kOk) __builtin_trap();
  p::Hello hello;
  std::uint8_t payload[p::kMaxPayload];
  p::Writer w(payload, sizeof(payload));
  hello.encode(w);
  feed_frame(app, p::MsgType::kHello, 1, payload, w.size());

  const std::uint8_t mode = data[0];
  ++data;
  --size;
  if ((mode & 1) == 0) {
    // Raw stream in chunks, with control ticks in between.
    std::size_t i = 0;
    while (i < size) {
      const std::size_t chunk = size - i < 17 ? size - i : 17;
      app.receive(data + i, chunk);
      i += chunk;
      tick(hal, app);
      app.poll();
    }
    // Standalone decoder on the whole input.
    p::Frame f;
    (void)p::decode_frame(data, size, &f);
  } else {
    // A sequence of frames: [type][seq lo][seq hi][len][payload...] ...
    std::size_t i = 0;
    while (i + 4 <= size) {
      const auto type = static_cast<p::MsgType>(data[i]);
      const auto seq = static_cast<std::uint16_t>(data[i + 1] | (data[i + 2] << 8));
      std::size_t n = data[i + 3] % (p::kMaxPayload + 1);
      i += 4;
      if (n > size - i) n = size - i;
      feed_frame(app, type, seq, data + i, n);
      i += n;
      for (int t = 0; t < 5; ++t) tick(hal, app);
      app.poll();
    }
  }
  p::Telemetry t;
  app.fill_telemetry(&t);
  if (!std::isfinite(t.time_us * 1.0)) __builtin_trap();
  return 0;
}
