#include "hcm/transport/result_journal.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>

#include "hcm/interface/json.hpp"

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

}  // namespace

ResultJournal::ResultJournal() : id_(RandomId()) {}

ResultJournal::~ResultJournal() {
  if (fd_ >= 0) ::close(fd_);
}

bool ResultJournal::Open(const std::string& path, std::string* why, std::size_t compact_after) {
  std::lock_guard lock(mutex_);
  if (fd_ >= 0) return Fail(why, "the journal is already open on '" + path_ + "'");
  pending_.clear();
  last_sequence_ = 0;
  bool have_header = false;
  std::size_t acknowledged = 0;
  off_t complete_bytes = 0;  // length of the file up to the end of its last complete line
  {
    std::ifstream in(path);
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      // A line without its newline can only be the last one, torn by a crash mid-write: cut off below.
      if (in.eof()) break;
      complete_bytes += static_cast<off_t>(line.size()) + 1;
      const std::string where = "journal '" + path + "' line " + std::to_string(number) + ": ";
      std::istringstream fields(line);
      char kind = 0;
      std::uint64_t sequence = 0;
      if (number == 1) {
        std::string id;
        if (!(fields >> kind >> id) || kind != 'H' || id.empty())
          return Fail(why, where + "missing the 'H <id>' header");
        id_ = id;
        have_header = true;
        continue;
      }
      if (!(fields >> kind >> sequence) || sequence == 0) return Fail(why, where + "malformed record");
      if (kind == 'R') {
        if (sequence <= last_sequence_)
          return Fail(why, where + "sequence " + std::to_string(sequence) + " is not increasing");
        std::string json;
        std::getline(fields >> std::ws, json);
        auto decoded = hi::FromJson<hi::WorkResult>(json);
        if (!decoded.ok()) return Fail(why, where + decoded.report.ToString());
        pending_.push_back({sequence, *decoded.value});
        last_sequence_ = sequence;
      } else if (kind == 'A') {
        std::erase_if(pending_, [&](const JournalEntry& e) { return e.sequence == sequence; });
        ++acknowledged;
      } else if (kind == 'N') {
        last_sequence_ = std::max(last_sequence_, sequence);
      } else {
        return Fail(why, where + "unknown record kind '" + std::string(1, kind) + "'");
      }
    }
  }
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) return Fail(why, "cannot open journal '" + path + "': " + std::strerror(errno));
  path_ = path;
  // Cut a torn last line off, so that the next record starts on its own line.
  if (::lseek(fd_, 0, SEEK_END) > complete_bytes && ::ftruncate(fd_, complete_bytes) != 0) {
    return Fail(why, "cannot repair journal '" + path + "': " + std::strerror(errno));
  }
  if (!have_header) {
    id_ = RandomId();
    if (::ftruncate(fd_, 0) != 0 || !WriteLine("H " + id_, why)) return false;
  }
  if (compact_after > 0 && acknowledged >= compact_after) return Compact(why);
  return true;
}

bool ResultJournal::Compact(std::string* why) {
  // Write the live state to a new file, sync it, and atomically put it in place of the old one.
  const std::string tmp = path_ + ".compact";
  std::string text = "H " + id_ + "\n";
  for (const JournalEntry& e : pending_) {
    text += "R " + std::to_string(e.sequence) + " " + hi::ToJson(e.result) + "\n";
  }
  // After the results, so that replay sees them in increasing order and then the counter's floor.
  if (last_sequence_ > 0) text += "N " + std::to_string(last_sequence_) + "\n";
  const int out = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (out < 0) return Fail(why, "cannot compact journal '" + path_ + "': " + std::strerror(errno));
  size_t done = 0;
  bool ok = true;
  while (ok && done < text.size()) {
    const ssize_t n = ::write(out, text.data() + done, text.size() - done);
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
  return true;
}

bool ResultJournal::is_open() const {
  std::lock_guard lock(mutex_);
  return fd_ >= 0;
}

bool ResultJournal::WriteLine(const std::string& line, std::string* why) {
  const std::string data = line + "\n";
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd_, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return Fail(why, "cannot write journal '" + path_ + "': " + std::strerror(errno));
    }
    done += static_cast<size_t>(n);
  }
  if (::fdatasync(fd_) != 0) return Fail(why, "cannot sync journal '" + path_ + "': " + std::strerror(errno));
  return true;
}

std::optional<std::uint64_t> ResultJournal::Append(const hi::WorkResult& result, std::string* why) {
  std::lock_guard lock(mutex_);
  if (fd_ < 0) {
    Fail(why, "the journal is not open");
    return std::nullopt;
  }
  const std::uint64_t sequence = last_sequence_ + 1;
  if (!WriteLine("R " + std::to_string(sequence) + " " + hi::ToJson(result), why)) return std::nullopt;
  last_sequence_ = sequence;
  pending_.push_back({sequence, result});
  return sequence;
}

bool ResultJournal::Acknowledge(hi::CommandId command_id, std::string* why) {
  std::lock_guard lock(mutex_);
  auto it = std::find_if(pending_.begin(), pending_.end(),
                         [&](const JournalEntry& e) { return e.result.command_id == command_id; });
  if (it == pending_.end())
    return Fail(why, "no unacknowledged result for command " + std::to_string(command_id));
  if (fd_ >= 0 && !WriteLine("A " + std::to_string(it->sequence), why)) return false;
  pending_.erase(it);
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

std::uint64_t ResultJournal::AppendInMemory(const hi::WorkResult& result) {
  std::lock_guard lock(mutex_);
  const std::uint64_t sequence = ++last_sequence_;
  pending_.push_back({sequence, result});
  return sequence;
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
