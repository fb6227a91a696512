#include "hcm/transport/result_journal.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>

#include "hcm/interface/json.hpp"
#include "hcm/interface/subsystem_ids.hpp"

namespace hi = hcm::interface;

namespace hcm::transport {
namespace {

bool Fail(std::string* why, std::string text) {
  if (why) *why = std::move(text);
  return false;
}

std::string RandomId() {
  std::random_device random;
  std::ostringstream id;
  id << std::hex << std::setw(8) << std::setfill('0') << random() << std::setw(8) << random();
  return id.str();
}

double UnixNow() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Length of the valid UTF-8 sequence at text[i], or 0 when the bytes there are not one.
std::size_t Utf8Length(std::string_view text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char lead = byte(i);
  std::size_t n = 0;
  if (lead < 0x80) return 1;
  if (lead >= 0xC2 && lead <= 0xDF) n = 2;
  if (lead >= 0xE0 && lead <= 0xEF) n = 3;
  if (lead >= 0xF0 && lead <= 0xF4) n = 4;
  if (n == 0 || i + n > text.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
  }
  const unsigned char second = byte(i + 1);
  if ((lead == 0xE0 && second < 0xA0) || (lead == 0xED && second > 0x9F) || (lead == 0xF0 && second < 0x90) ||
      (lead == 0xF4 && second > 0x8F)) {
    return 0;  // overlong, surrogate or beyond U+10FFFF
  }
  return n;
}

// `text` as valid UTF-8 (an invalid byte becomes U+FFFD) of at most `max_bytes`, cut at a character boundary
// and then ending in "… (N more bytes)". Protobuf refuses to send a string that is not UTF-8.
std::string BoundText(std::string_view text, std::size_t max_bytes) {
  std::string out;
  out.reserve(std::min(text.size(), max_bytes));
  std::size_t i = 0;
  const std::size_t room = max_bytes > 32 ? max_bytes - 32 : max_bytes;  // for the suffix
  while (i < text.size()) {
    const std::size_t n = Utf8Length(text, i);
    const std::string_view piece = n == 0 ? std::string_view("\xEF\xBF\xBD") : text.substr(i, n);
    if (out.size() + piece.size() > room && text.size() > max_bytes) {
      out += "… (" + std::to_string(text.size() - i) + " more bytes)";
      return out;
    }
    out += piece;
    i += n == 0 ? 1 : n;
  }
  return out;
}

}  // namespace

hi::WorkResult BoundResult(hi::WorkResult result, const ResultLimits& limits) {
  if (limits.max_errors > 0 && result.errors.size() > limits.max_errors) {
    const std::size_t more = result.errors.size() - (limits.max_errors - 1);
    result.errors.resize(limits.max_errors - 1);
    result.errors.push_back(
        {hi::subsystem::kManipulationFunction, "… and " + std::to_string(more) + " more errors"});
  }
  for (hi::ErrorInfo& error : result.errors)
    error.message = BoundText(error.message, limits.max_message_bytes);
  return result;
}

ResultJournal::ResultJournal() : id_(RandomId()) {}

ResultJournal::~ResultJournal() {
  if (fd_ >= 0) ::close(fd_);
}

bool ResultJournal::Open(const std::string& path, std::string* why, std::size_t compact_after) {
  std::lock_guard lock(mutex_);
  if (fd_ >= 0) return Fail(why, "the journal is already open on '" + path_ + "'");
  if (last_sequence_ > 0 || !open_.empty())
    return Fail(why, "the journal already holds records: open it first");
  std::size_t dropped = 0;  // records a compaction would drop (acknowledgements, withdrawals)
  off_t complete_bytes = 0;
  id_.clear();
  if (!Replay(path, &dropped, &complete_bytes, why)) {
    pending_.clear();
    open_.clear();
    last_sequence_ = 0;
    id_ = RandomId();
    return false;
  }
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) return Fail(why, "cannot open journal '" + path + "': " + std::strerror(errno));
  path_ = path;
  good_bytes_ = complete_bytes;
  // Cut a torn last line off, so that the next record starts on its own line (works on a full disk too).
  if (::lseek(fd_, 0, SEEK_END) > complete_bytes && ::ftruncate(fd_, complete_bytes) != 0) {
    return Fail(why, "cannot repair journal '" + path + "': " + std::strerror(errno));
  }
  if (id_.empty()) {
    id_ = RandomId();
    good_bytes_ = 0;
    must_truncate_ = true;  // an empty file, or a torn header: start it afresh
    unwritten_.push_front("H " + id_);
  }
  for (const Reception& r : open_) interrupted_.push_back({r.command_id, r.received_unix_s});
  if (FlushLocked() && compact_after > 0 && dropped >= compact_after) (void)Compact(nullptr);
  return true;
}

bool ResultJournal::Replay(const std::string& path, std::size_t* dropped, off_t* complete_bytes,
                           std::string* why) {
  std::ifstream in(path);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    // A line without its newline can only be the last one, torn by a crash mid-write: cut off by Open.
    if (in.eof()) break;
    *complete_bytes += static_cast<off_t>(line.size()) + 1;
    const std::string where = "journal '" + path + "' line " + std::to_string(number) + ": ";
    if (number == 1) {
      std::istringstream fields(line);
      char kind = 0;
      std::string id;
      if (!(fields >> kind >> id) || kind != 'H' || id.empty())
        return Fail(why, where + "missing the 'H <id>' header");
      id_ = id;
      continue;
    }
    if (!ReplayRecord(line, where, dropped, why)) return false;
  }
  return true;
}

bool ResultJournal::ReplayRecord(const std::string& line, const std::string& where, std::size_t* dropped,
                                 std::string* why) {
  std::istringstream fields(line);
  char kind = 0;
  std::uint64_t number = 0;
  if (!(fields >> kind >> number)) return Fail(why, where + "malformed record");
  if (kind == 'C') {
    double received = 0.0;
    if (!(fields >> received)) return Fail(why, where + "malformed record");
    open_.push_back({number, received});
    return true;
  }
  if (kind == 'W') {
    const auto newest = std::find_if(open_.rbegin(), open_.rend(),
                                     [&](const Reception& r) { return r.command_id == number; });
    if (newest != open_.rend()) open_.erase(std::next(newest).base());
    ++*dropped;  // the C and W records go at the next compaction
    return true;
  }
  if (number == 0) return Fail(why, where + "malformed record");
  if (kind == 'R') {
    if (number <= last_sequence_)
      return Fail(why, where + "sequence " + std::to_string(number) + " is not increasing");
    std::string json;
    std::getline(fields >> std::ws, json);
    auto decoded = hi::FromJson<hi::WorkResult>(json);
    if (!decoded.ok()) return Fail(why, where + decoded.report.ToString());
    SettleReception(decoded.value->command_id);
    pending_.push_back({number, BoundResult(std::move(*decoded.value))});
    last_sequence_ = number;
  } else if (kind == 'A') {
    std::erase_if(pending_, [&](const JournalEntry& e) { return e.sequence == number; });
    ++*dropped;
  } else if (kind == 'N') {
    last_sequence_ = std::max(last_sequence_, number);
  } else {
    return Fail(why, where + "unknown record kind '" + std::string(1, kind) + "'");
  }
  return true;
}

void ResultJournal::SettleReception(hi::CommandId command_id) {
  const auto same = [&](const auto& r) { return r.command_id == command_id; };
  if (auto it = std::find_if(open_.begin(), open_.end(), same); it != open_.end()) open_.erase(it);
  if (auto it = std::find_if(interrupted_.begin(), interrupted_.end(), same); it != interrupted_.end())
    interrupted_.erase(it);
}

bool ResultJournal::Compact(std::string* why) {
  // Write the live state to a new file, sync it, and atomically put it in place of the old one.
  const std::string tmp = path_ + ".compact";
  std::ostringstream text;
  text << "H " << id_ << "\n";
  for (const JournalEntry& e : pending_) text << "R " << e.sequence << " " << hi::ToJson(e.result) << "\n";
  // After the results, so that replay sees them in increasing order and then the counter's floor; open
  // receptions last, since none of these results settles them.
  if (last_sequence_ > 0) text << "N " << last_sequence_ << "\n";
  text << std::fixed << std::setprecision(3);
  for (const Reception& r : open_) text << "C " << r.command_id << " " << r.received_unix_s << "\n";
  const std::string data = text.str();
  const int out = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (out < 0) return Fail(why, "cannot compact journal '" + path_ + "': " + std::strerror(errno));
  size_t done = 0;
  bool ok = true;
  while (ok && done < data.size()) {
    const ssize_t n = ::write(out, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    ok = n > 0;
    if (ok) done += static_cast<size_t>(n);
  }
  ok = ok && ::fdatasync(out) == 0;
  ::close(out);
  if (!ok || ::rename(tmp.c_str(), path_.c_str()) != 0) {
    ::unlink(tmp.c_str());
    return Fail(why, "cannot compact journal '" + path_ + "': " + std::strerror(errno));
  }
  // Make the rename itself durable.
  const size_t slash = path_.rfind('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path_.substr(0, slash));
  if (const int d = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); d >= 0) {
    (void)::fsync(d);
    ::close(d);
  }
  ::close(fd_);
  fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0) return Fail(why, "cannot reopen journal '" + path_ + "': " + std::strerror(errno));
  good_bytes_ = static_cast<off_t>(data.size());
  return true;
}

bool ResultJournal::is_open() const {
  std::lock_guard lock(mutex_);
  return fd_ >= 0;
}

bool ResultJournal::WriteWhole(const std::string& record) {
  const std::string data = record + "\n";
  size_t done = 0;
  int error = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd_, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      error = n < 0 ? errno : ENOSPC;
      break;
    }
    done += static_cast<size_t>(n);
  }
  if (error == 0 && ::fdatasync(fd_) != 0) error = errno;
  if (error == 0) {
    good_bytes_ += static_cast<off_t>(data.size());
    return true;
  }
  failure_ = "cannot write journal '" + path_ + "': " + std::strerror(error);
  // Never leave part of a record behind: the next one would be appended onto it.
  must_truncate_ = ::ftruncate(fd_, good_bytes_) != 0;
  return false;
}

bool ResultJournal::FlushLocked() {
  if (fd_ < 0) {
    failure_ = "the journal is not open";
    return false;
  }
  if (must_truncate_) {
    if (::ftruncate(fd_, good_bytes_) != 0) {
      failure_ = "cannot repair journal '" + path_ + "': " + std::strerror(errno);
      return false;
    }
    must_truncate_ = false;
  }
  while (!unwritten_.empty()) {
    if (!WriteWhole(unwritten_.front())) return false;
    unwritten_.pop_front();
  }
  failure_.clear();
  return true;
}

JournalHealth ResultJournal::HealthLocked() const {
  JournalHealth health;
  health.writable = fd_ >= 0 && unwritten_.empty() && !must_truncate_;
  health.unwritten = unwritten_.size();
  health.failure = failure_;
  return health;
}

JournalHealth ResultJournal::Flush() {
  std::lock_guard lock(mutex_);
  FlushLocked();
  return HealthLocked();
}

JournalHealth ResultJournal::health() const {
  std::lock_guard lock(mutex_);
  return HealthLocked();
}

bool ResultJournal::RecordReception(hi::CommandId command_id, std::string* why) {
  std::lock_guard lock(mutex_);
  if (!FlushLocked()) return Fail(why, failure_);
  const double now = UnixNow();
  std::ostringstream record;
  record << "C " << command_id << " " << std::fixed << std::setprecision(3) << now;
  if (!WriteWhole(record.str())) return Fail(why, failure_);
  open_.push_back({command_id, now});
  return true;
}

void ResultJournal::WithdrawReception(hi::CommandId command_id) {
  std::lock_guard lock(mutex_);
  const auto newest = std::find_if(open_.rbegin(), open_.rend(),
                                   [&](const Reception& r) { return r.command_id == command_id; });
  if (newest == open_.rend()) return;
  open_.erase(std::next(newest).base());
  unwritten_.push_back("W " + std::to_string(command_id));
  FlushLocked();
}

std::vector<InterruptedCommand> ResultJournal::interrupted() const {
  std::lock_guard lock(mutex_);
  return interrupted_;
}

std::uint64_t ResultJournal::Append(const hi::WorkResult& result) {
  std::lock_guard lock(mutex_);
  const std::uint64_t sequence = ++last_sequence_;
  hi::WorkResult bounded = BoundResult(result);
  unwritten_.push_back("R " + std::to_string(sequence) + " " + hi::ToJson(bounded));
  SettleReception(bounded.command_id);
  pending_.push_back({sequence, std::move(bounded)});
  FlushLocked();
  return sequence;
}

bool ResultJournal::Acknowledge(hi::CommandId command_id, std::string* why) {
  std::lock_guard lock(mutex_);
  auto it = std::find_if(pending_.begin(), pending_.end(),
                         [&](const JournalEntry& e) { return e.result.command_id == command_id; });
  if (it == pending_.end())
    return Fail(why, "no unacknowledged result for command " + std::to_string(command_id));
  unwritten_.push_back("A " + std::to_string(it->sequence));
  pending_.erase(it);
  FlushLocked();
  return true;
}

std::vector<JournalEntry> ResultJournal::Unacknowledged(std::uint64_t after) const {
  std::lock_guard lock(mutex_);
  std::vector<JournalEntry> out;
  for (const JournalEntry& e : pending_) {
    if (e.sequence > after) out.push_back(e);
  }
  return out;
}

std::string ResultJournal::id() const {
  std::lock_guard lock(mutex_);
  return id_;
}

std::uint64_t ResultJournal::last_sequence() const {
  std::lock_guard lock(mutex_);
  return last_sequence_;
}

}  // namespace hcm::transport
