// The interface table's rows (qdd/interface.hpp) as data: the message table the app, the client,
// the bindings and the docs read, and the description's fingerprint the handshake carries.
#include <cstring>

#include "qdd/protocol.hpp"

namespace qdd::protocol {

namespace {
// Payload bytes of a row: its struct's, or for an opaque variable payload (Ping, Pong) the
// largest it may carry.
template <class S>
constexpr std::size_t largest(unsigned rules) {
  return (rules & kVariable) != 0 && detail::payload_size<S>() == 0 ? kMaxPingPayload
                                                                     : detail::payload_size<S>();
}
#define QDD_MSG_INFO(name, id, payload, answer, rules, meaning)                                \
  MessageInfo{MsgType::k##name, #name, payload::kName, largest<payload>(rules),              \
              MsgType::k##answer, static_cast<std::uint8_t>(rules), meaning,                  \
              detail::payload_fields<payload>(), detail::payload_field_count<payload>()},
constexpr MessageInfo kMessages[] = {QDD_MESSAGES(QDD_MSG_INFO)};
#undef QDD_MSG_INFO
constexpr std::size_t kMessageCount = sizeof(kMessages) / sizeof(kMessages[0]);

// The same rows without their text: what the app's dispatch and the client read (so the
// descriptions above are linked only where messages() is, not into the MCU's flash).
#define QDD_MSG_RULE(name, id, payload, answer, rules, meaning)                 \
  MessageRow{MsgType::k##name, static_cast<std::uint8_t>(largest<payload>(rules)), \
              MsgType::k##answer, static_cast<std::uint8_t>(rules)},
constexpr MessageRow kRows[] = {QDD_MESSAGES(QDD_MSG_RULE)};
#undef QDD_MSG_RULE
static_assert(sizeof(kRows) / sizeof(kRows[0]) == kMessageCount, "one rule per message");
}  // namespace

const MessageRow* message_row(MsgType type) {
  for (const MessageRow& m : kRows)
    if (m.type == type) return &m;
  return nullptr;
}

const MessageInfo* messages(std::size_t* count) {
  *count = kMessageCount;
  return kMessages;
}

const MessageInfo* message_info(MsgType type) {
  for (const MessageInfo& m : kMessages)
    if (m.type == type) return &m;
  return nullptr;
}

std::uint32_t config_hash(const HandConfig<float>& config) {
  std::size_t n = 0;
  const ConfigField<float>* fields = config_fields<float>(&n);
  HandConfig<float>& c = const_cast<HandConfig<float>&>(config);  // read only
  std::uint32_t h = 2166136261u;
  for (std::size_t i = 0; i < n; ++i) {
    const float v = fields[i].ref(c);
    std::uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof(bits));
    for (int b = 0; b < 4; ++b) {
      h ^= (bits >> (8 * b)) & 0xFFu;
      h *= 16777619u;
    }
  }
  return h;
}

}  // namespace qdd::protocol
