// The link protocol's framing: CRC-16, COBS, frames and the little-endian writer and reader
// (qdd/protocol.hpp). The message layouts come from the interface table (messages.cpp).
#include "qdd/protocol.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace qdd::protocol {

std::uint16_t crc16(const std::uint8_t* data, std::size_t n, std::uint16_t crc) {
  for (std::size_t i = 0; i < n; ++i) {
    crc = static_cast<std::uint16_t>(crc ^ (static_cast<std::uint16_t>(data[i]) << 8));
    for (int b = 0; b < 8; ++b)
      crc = (crc & 0x8000u) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021u)
                            : static_cast<std::uint16_t>(crc << 1);
  }
  return crc;
}

Status cobs_encode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap,
                   std::size_t* out_n) {
  // Worst case n + n/254 + 1 bytes; checked as we go so that nothing writes past cap.
  if (cap < 1) return Status::kBufferTooSmall;
  std::size_t code_at = 0, o = 1;
  std::uint8_t code = 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      if (o >= cap) return Status::kBufferTooSmall;
      code_at = o++;
      code = 1;
    } else {
      if (o >= cap) return Status::kBufferTooSmall;
      out[o++] = in[i];
      if (++code == 0xFF) {
        out[code_at] = code;
        if (o >= cap) return Status::kBufferTooSmall;
        code_at = o++;
        code = 1;
      }
    }
  }
  out[code_at] = code;
  *out_n = o;
  return Status::kOk;
}

Status cobs_decode(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t cap,
                   std::size_t* out_n) {
  std::size_t i = 0, o = 0;
  while (i < n) {
    const std::uint8_t code = in[i++];
    if (code == 0) return Status::kBadFrame;
    if (i + code - 1 > n) return Status::kBadFrame;
    for (std::uint8_t k = 1; k < code; ++k) {
      if (in[i] == 0) return Status::kBadFrame;
      if (o >= cap) return Status::kBufferTooSmall;
      out[o++] = in[i++];
    }
    // A code below 0xFF stands for a zero byte, except at the very end of the block.
    if (code != 0xFF && i < n) {
      if (o >= cap) return Status::kBufferTooSmall;
      out[o++] = 0;
    }
  }
  *out_n = o;
  return Status::kOk;
}

Status encode_frame(const Frame& frame, std::uint8_t* out, std::size_t cap, std::size_t* out_n) {
  if (frame.length > kMaxPayload) return Status::kBufferTooSmall;
  std::uint8_t raw[kMaxRaw];
  raw[0] = static_cast<std::uint8_t>(frame.type);
  raw[1] = static_cast<std::uint8_t>(frame.seq & 0xFF);
  raw[2] = static_cast<std::uint8_t>(frame.seq >> 8);
  std::memcpy(raw + kHeaderSize, frame.payload, frame.length);
  const std::size_t body = kHeaderSize + frame.length;
  const std::uint16_t crc = crc16(raw, body);
  raw[body] = static_cast<std::uint8_t>(crc & 0xFF);
  raw[body + 1] = static_cast<std::uint8_t>(crc >> 8);
  // A delimiter before and after: noise on the line ends at the first one, so it costs at
  // most the garbled bytes, never the frame that follows.
  std::size_t n = 0;
  if (cap < 2) return Status::kBufferTooSmall;
  out[0] = 0;
  const Status s = cobs_encode(raw, body + kCrcSize, out + 1, cap - 2, &n);
  if (s != Status::kOk) return s;
  out[1 + n] = 0;
  *out_n = n + 2;
  return Status::kOk;
}

Status make_frame(MsgType type, std::uint16_t seq, const std::uint8_t* payload, std::size_t n,
                  Frame* out) {
  if (n > kMaxPayload) return Status::kBufferTooSmall;
  out->type = type;
  out->seq = seq;
  out->length = static_cast<std::uint8_t>(n);
  if (n > 0) std::memcpy(out->payload, payload, n);
  return Status::kOk;
}

Status decode_frame(const std::uint8_t* wire, std::size_t n, Frame* frame) {
  std::uint8_t raw[kMaxRaw];
  std::size_t len = 0;
  if (n > kMaxWire) return Status::kBadFrame;
  const Status s = cobs_decode(wire, n, raw, sizeof(raw), &len);
  if (s != Status::kOk) return Status::kBadFrame;
  if (len < kHeaderSize + kCrcSize) return Status::kBadFrame;
  const std::size_t body = len - kCrcSize;
  const std::uint16_t crc =
      static_cast<std::uint16_t>(raw[body] | (static_cast<std::uint16_t>(raw[body + 1]) << 8));
  if (crc16(raw, body) != crc) return Status::kCrcMismatch;
  frame->type = static_cast<MsgType>(raw[0]);
  frame->seq = static_cast<std::uint16_t>(raw[1] | (static_cast<std::uint16_t>(raw[2]) << 8));
  frame->length = static_cast<std::uint8_t>(body - kHeaderSize);
  std::memcpy(frame->payload, raw + kHeaderSize, frame->length);
  return Status::kOk;
}

FrameReader::Result FrameReader::push(std::uint8_t byte, Frame* frame, Status* error) {
  if (byte != 0) {
    if (used_ < sizeof(buf_))
      buf_[used_++] = byte;
    else
      overflow_ = true;
    return Result::kNone;
  }
  const std::size_t n = used_;
  const bool overflow = overflow_;
  reset();
  if (n == 0) return Result::kNone;  // back-to-back delimiters are allowed (resync idiom)
  if (overflow) {
    *error = Status::kBadFrame;
    return Result::kError;
  }
  const Status s = decode_frame(buf_, n, frame);
  if (s != Status::kOk) {
    *error = s;
    return Result::kError;
  }
  return Result::kFrame;
}

void Writer::u8(std::uint8_t v) {
  if (used_ + 1 > cap_) {
    ok_ = false;
    return;
  }
  buf_[used_++] = v;
}
void Writer::u16(std::uint16_t v) {
  u8(static_cast<std::uint8_t>(v & 0xFF));
  u8(static_cast<std::uint8_t>(v >> 8));
}
void Writer::u32(std::uint32_t v) {
  u16(static_cast<std::uint16_t>(v & 0xFFFF));
  u16(static_cast<std::uint16_t>(v >> 16));
}
void Writer::f32(float v) {
  std::uint32_t bits;
  static_assert(sizeof(bits) == sizeof(v), "binary32");
  std::memcpy(&bits, &v, sizeof(bits));
  u32(bits);
}
void Writer::scaled(float v, float scale) {
  if (std::isnan(v)) {
    i16(INT16_MIN);
    return;
  }
  const float c = v / scale;
  const float lim = 32767.0f;
  i16(static_cast<std::int16_t>(c > lim ? lim : (c < -lim ? -lim : std::nearbyint(c))));
}

std::uint8_t Reader::u8() {
  if (used_ + 1 > n_) {
    ok_ = false;
    return 0;
  }
  return buf_[used_++];
}
std::uint16_t Reader::u16() {
  const std::uint16_t lo = u8();
  const std::uint16_t hi = u8();
  return static_cast<std::uint16_t>(lo | (hi << 8));
}
std::uint32_t Reader::u32() {
  const std::uint32_t lo = u16();
  const std::uint32_t hi = u16();
  return lo | (hi << 16);
}
float Reader::f32() {
  const std::uint32_t bits = u32();
  float v;
  std::memcpy(&v, &bits, sizeof(v));
  return v;
}
float Reader::scaled(float scale) {
  const std::int16_t c = i16();
  return c == INT16_MIN ? NAN : static_cast<float>(c) * scale;
}

}  // namespace qdd::protocol
