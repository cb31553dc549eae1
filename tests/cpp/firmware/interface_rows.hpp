#pragma once
// The interface table's rows as the generated structs see them: per message type, its payload
// struct's name, a default payload and a decoder (tests/cpp/firmware/test_interface.cpp).
// Included by that one test only, inside its anonymous namespace.

// ---- The table's rows as the generated structs see them ------------------------------------

template <class S>
S default_msg() {
  S m{};
  if constexpr (std::is_same_v<S, p::Telemetry>) m.columns = p::kAllTelemetryColumns;
  return m;
}

template <class S>
Bytes encode(const S& m) {
  p::Frame f;
  EXPECT_TRUE(p::pack(p::MsgType::kPing, 0, m, &f));
  return Bytes(f.payload, f.payload + f.length);
}

template <class S>
bool unpack_as(const p::Frame& f) {
  S m = default_msg<S>();
  return p::unpack(f, &m);
}

struct RowOps {
  p::MsgType type;
  const char* payload;               // the struct's name as the X-macro row names it
  const char* struct_name;           // the struct's kName
  Bytes (*default_payload)();        // a default-constructed struct, encoded (through pack)
  bool (*unpack)(const p::Frame&);   // unpack() into the struct
};

template <class S>
Bytes default_payload() {
  return encode(default_msg<S>());
}

const std::vector<RowOps>& row_ops() {
  static const std::vector<RowOps> ops = {
#define QDD_TEST_ROW(name, id, payload, answer, rules, meaning)                      \
  RowOps{p::MsgType::k##name, #payload, p::payload::kName, &default_payload<p::payload>, \
         &unpack_as<p::payload>},
      QDD_MESSAGES(QDD_TEST_ROW)
#undef QDD_TEST_ROW
  };
  return ops;
}

const RowOps& ops_of(p::MsgType t) {
  for (const RowOps& o : row_ops())
    if (o.type == t) return o;
  static const RowOps none{};
  ADD_FAILURE() << "no ops for type " << static_cast<int>(t);
  return none;
}

std::vector<const p::MessageInfo*> rows() {
  std::size_t n = 0;
  const p::MessageInfo* m = p::messages(&n);
  std::vector<const p::MessageInfo*> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(&m[i]);
  return out;
}

std::vector<const p::MessageInfo*> host_rows() {
  std::vector<const p::MessageInfo*> out;
  for (const p::MessageInfo* m : rows())
    if ((m->rules & p::kFromDevice) == 0) out.push_back(m);
  return out;
}

// Every struct with fields, by name (the payloads and the structs nested in them).
struct StructFields {
  const char* name;
  const p::FieldInfo* fields;
  std::size_t count;
  std::size_t size;
};
template <class S>
void add_struct(std::vector<StructFields>* v) {
  if constexpr (!std::is_same_v<S, p::Telemetry>) {
    for (const StructFields& s : *v)
      if (std::strcmp(s.name, S::kName) == 0) return;
    v->push_back({S::kName, S::fields(), S::kFieldCount, S::kSize});
  }
}
const std::vector<StructFields>& all_structs() {
  static const std::vector<StructFields> v = [] {
    std::vector<StructFields> out;
#define QDD_TEST_STRUCT(name, id, payload, answer, rules, meaning) add_struct<p::payload>(&out);
    QDD_MESSAGES(QDD_TEST_STRUCT)
#undef QDD_TEST_STRUCT
    add_struct<p::MotorCalibration>(&out);  // nested in CalibrationResultMsg only
    return out;
  }();
  return v;
}
const StructFields* struct_named(const char* name) {
  for (const StructFields& s : all_structs())
    if (std::strcmp(s.name, name) == 0) return &s;
  return nullptr;
}

bool primitive(const char* type) {
  for (const char* t : {"u8", "i8", "u16", "u32", "f32"})
    if (std::strcmp(type, t) == 0) return true;
  return false;
}

// One primitive element of a payload: a scalar, one half of a pair, or one inside a nested
// struct, at its byte offset (from the FieldInfo sizes, in table order).
struct FlatField {
  std::string path;  // e.g. "then.force_limit[1]"
  const p::FieldInfo* info;
  std::size_t offset;
  std::size_t size;
};
void flatten(const p::FieldInfo* fields, std::size_t count, std::size_t base,
             const std::string& prefix, std::vector<FlatField>* out) {
  std::size_t offset = base;
  for (std::size_t i = 0; i < count; ++i) {
    const p::FieldInfo& f = fields[i];
    const std::size_t element = f.bytes / f.count;
    for (std::size_t k = 0; k < f.count; ++k) {
      std::string path = prefix + f.name;
      if (f.count > 1) path += "[" + std::to_string(k) + "]";
      const std::size_t at = offset + k * element;
      if (primitive(f.type)) {
        out->push_back({path, &f, at, element});
      } else {
        const StructFields* s = struct_named(f.type);
        EXPECT_NE(s, nullptr) << "field " << path << " of unknown struct type " << f.type;
        if (s != nullptr) flatten(s->fields, s->count, at, path + ".", out);
      }
    }
    offset += f.bytes;
  }
}

// Writes v as the field's wire type at `at` (little-endian).
void put_value(std::uint8_t* at, const char* type, double v) {
  p::Writer w(at, 4);
  if (std::strcmp(type, "f32") == 0) w.f32(static_cast<float>(v));
  if (std::strcmp(type, "u8") == 0 || std::strcmp(type, "i8") == 0)
    w.u8(static_cast<std::uint8_t>(static_cast<std::int64_t>(v)));
  if (std::strcmp(type, "u16") == 0) w.u16(static_cast<std::uint16_t>(v));
  if (std::strcmp(type, "u32") == 0) w.u32(static_cast<std::uint32_t>(v));
}


