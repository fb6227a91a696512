// The durable record of the work results a FunctionServer has to deliver: an append-only file, fsync'd after
// every record, so that a result survives a crash of the server the moment SendWorkResult returns.
//
// File format (text, one record a line, never rewritten in place):
//   H <journal id>                                                 first line: a random 16-hex-digit id
//   R <sequence> <WorkResult as one-line JSON (interface codec)>   a result to deliver
//   A <sequence>                                                   that result was acknowledged
//   N <sequence>                                                   (after compaction) sequences continue
//   above
// Opening a journal with at least `compact_after` acknowledgements compacts it: the unacknowledged results
// are written to "<path>.compact", synced and renamed over the journal (atomic), keeping the id and
// sequences. Opening an existing journal replays it; a torn last line (a crash in the middle of a write) is
// ignored, any other malformed line makes Open() fail naming the line. Thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "hcm/interface/types.hpp"

namespace hcm::transport {

namespace hi = hcm::interface;

struct JournalEntry {
  std::uint64_t sequence = 0;  // journal position, from 1, strictly increasing
  hi::WorkResult result;
};

class ResultJournal {
 public:
  ResultJournal();
  ~ResultJournal();
  ResultJournal(const ResultJournal&) = delete;
  ResultJournal& operator=(const ResultJournal&) = delete;

  // Opens (creating if needed) and replays the journal at `path`, compacting it when it holds at least
  // `compact_after` acknowledgements (0 = never). False with the reason on failure.
  bool Open(const std::string& path, std::string* why, std::size_t compact_after = 1024);
  bool is_open() const;
  const std::string& path() const { return path_; }

  // Appends a result and fsyncs. Returns its sequence, or nullopt (with why) when the write failed.
  std::optional<std::uint64_t> Append(const hi::WorkResult& result, std::string* why = nullptr);
  // For a result that could not be written (or before Open): kept and delivered from memory only, so it is
  // lost if the process ends before it is acknowledged.
  std::uint64_t AppendInMemory(const hi::WorkResult& result);
  // Acknowledges the oldest unacknowledged result with this command ID (journaled and fsync'd). Returns
  // false when there is none.
  bool Acknowledge(hi::CommandId command_id, std::string* why = nullptr);

  // Every unacknowledged result with a sequence greater than `after`, in journal order.
  std::vector<JournalEntry> Unacknowledged(std::uint64_t after = 0) const;
  std::uint64_t last_sequence() const;
  // Identifies this journal file (its "H" line): sequences are only comparable within one journal id.
  std::string id() const;

 private:
  bool WriteLine(const std::string& line, std::string* why);
  bool Compact(std::string* why);

  mutable std::mutex mutex_;
  std::string path_;
  std::string id_;
  int fd_ = -1;
  std::uint64_t last_sequence_ = 0;
  std::vector<JournalEntry> pending_;  // unacknowledged, in order
};

}  // namespace hcm::transport
