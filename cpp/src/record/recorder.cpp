#include "record/recorder.hpp"

namespace qdd::record {

void FingerRecorder::start(std::size_t capacity) {
  t_.clear();
  t_.reserve(capacity);
  for (std::size_t k = 0; k < kColumnCount; ++k) {
    columns_[k].clear();
    const ColumnInfo& info = columns()[k];
    if (has(info.id)) columns_[k].reserve(capacity * info.width);
  }
  recording_ = true;
}

void FingerRecorder::add(double t, const FingerReport& report, const PlantTruth* truth) {
  if (!recording_) return;
  t_.push_back(t);
  double v[2];
  for (std::size_t k = 0; k < kColumnCount; ++k) {
    const ColumnInfo& info = columns()[k];
    if (!has(info.id)) continue;
    column_values(info.id, report, truth, v);
    columns_[k].push_back(v[0]);
    if (info.width == 2) columns_[k].push_back(v[1]);
  }
}

namespace {
// Moves the first n values of `from` to `to`, keeping the rest in `from`.
void move_front(std::vector<double>& from, std::vector<double>& to, std::size_t n) {
  const auto end = from.begin() + static_cast<std::ptrdiff_t>(n);
  to.assign(from.begin(), end);
  from.erase(from.begin(), end);
}
}  // namespace

void FingerRecorder::take(FingerRecorder* out, std::size_t max_rows) {
  const std::size_t n = max_rows < rows() ? max_rows : rows();
  out->backend_ = backend_;
  out->set_ = set_;
  out->recording_ = false;
  move_front(t_, out->t_, n);
  for (std::size_t k = 0; k < kColumnCount; ++k) {  // a column not recorded stays empty
    move_front(columns_[k], out->columns_[k], has(columns()[k].id) ? n * columns()[k].width : 0);
  }
}

}  // namespace qdd::record
