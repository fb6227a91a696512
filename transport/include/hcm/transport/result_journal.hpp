// The durable record of a FunctionServer's promises: which work commands it received (each owes exactly one
// work result) and which results it has to deliver. An append-only file; every record is written whole and
// fsync'd, so that a reception or a result survives a crash of the server the moment the call that made it
// returns.
//
// File format (text, one record a line, never rewritten in place):
//   H <journal id>                                                 first line: a random 16-hex-digit id
//   C <command id> <unix time s>                                   command received: a result must follow
//   W <command id>                                                 that reception was withdrawn (the function
//                                                                  answered busy / fatalError, not received)
//   R <sequence> <WorkResult as one-line JSON (interface codec)>   a result to deliver; it settles the oldest
//                                                                  open reception of its command ID
//   A <sequence>                                                   that result was acknowledged
//   N <sequence>                                                   (after compaction) sequences continue
//   above
//
// Writes are all-or-nothing: a record is written, then fdatasync'd; a short or failed write, or a failed
// sync, is cut off again (ftruncate back to the end of the last good record), so the file only ever holds
// whole records. A record that cannot be written (a full disk, a file size limit) is kept in memory, in
// order, and written before anything else at the next attempt; health() says so until it is on disk. A result
// is therefore never lost while the process lives, and every reception is refused (RecordReception false)
// until the journal is writable again.
//
// Opening replays the file: receptions with no result and not withdrawn are interrupted() — their commands
// were received by a process that ended before their results were written; the owner gives each one result.
// Opening with at least `compact_after` acknowledgements and withdrawn receptions compacts the file: the live
// state goes to
// "<path>.compact", is synced and renamed over the journal (atomic), keeping the id and sequences. A torn
// last line (a crash mid-write) is cut off; any other malformed line makes Open() fail naming the line.
// Results are bounded (BoundResult) when appended and when replayed, so that no record is too large to
// deliver. Thread-safe.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "hcm/interface/types.hpp"

namespace hcm::transport {

// What one WorkResult may carry, so that it stays far below gRPC's 4 MiB message limit whatever the function
// puts in it (a command with 200,000 problems, a subsystem that returns a megabyte of text).
struct ResultLimits {
  std::size_t max_errors = 50;           // beyond: the first max_errors - 1, then "… and N more errors"
  std::size_t max_message_bytes = 2048;  // each ErrorInfo message, cut at a UTF-8 character boundary
};

// `result` within `limits`: longer messages end in "… (N more bytes)", surplus errors are summarised in the
// last ErrorInfo ("… and N more errors", subsystem kManipulationFunction). Unchanged when already within.
interface::WorkResult BoundResult(interface::WorkResult result, const ResultLimits& limits = {});

struct JournalEntry {
  std::uint64_t sequence = 0;  // journal position, from 1, strictly increasing
  interface::WorkResult result;
};

// A command received by an earlier process whose result never made it into the journal.
struct InterruptedCommand {
  interface::CommandId command_id = 0;
  double received_unix_s = 0.0;  // when it was received (wall clock, s since 1970)
};

// Whether everything recorded is on disk.
struct JournalHealth {
  bool writable = true;       // true: every record is on disk
  std::size_t unwritten = 0;  // records kept in memory only, waiting to be written
  std::string failure;  // why the last write failed, e.g. "cannot write journal 'j': No space left on device"
};

class ResultJournal {
 public:
  ResultJournal();
  ~ResultJournal();
  ResultJournal(const ResultJournal&) = delete;
  ResultJournal& operator=(const ResultJournal&) = delete;

  // Opens (creating if needed) and replays the journal at `path`, compacting it when it holds at least
  // `compact_after` acknowledgements and withdrawals (0 = never; a compaction that fails leaves the journal
  // as it was). False with the reason when the file cannot be opened or is damaged; a file that can be opened
  // but not written (a full disk) opens, with health() not writable.
  bool Open(const std::string& path, std::string* why, std::size_t compact_after = 1024);
  bool is_open() const;
  const std::string& path() const { return path_; }

  // Records that `command_id` is about to be received, durably. False (with why) when that cannot be written:
  // the command must then be refused. After true, either a result for it (Append) or WithdrawReception
  // follows.
  bool RecordReception(interface::CommandId command_id, std::string* why = nullptr);
  // The newest open reception of `command_id` was not answered `received` after all.
  void WithdrawReception(interface::CommandId command_id);
  // The receptions of earlier processes that have no result (see above), in the order they were received.
  std::vector<InterruptedCommand> interrupted() const;

  // Appends BoundResult(result) and returns its sequence. It is written and fsync'd at once when possible,
  // otherwise kept in memory until a later write succeeds (health() tells); either way it is delivered.
  std::uint64_t Append(const interface::WorkResult& result);
  // Acknowledges the oldest unacknowledged result with this command ID: it is no longer delivered, and the
  // acknowledgement is written (or kept until the disk takes it). False when there is none.
  bool Acknowledge(interface::CommandId command_id, std::string* why = nullptr);
  // Writes what is kept in memory, if the disk takes it now; returns health() afterwards.
  JournalHealth Flush();
  JournalHealth health() const;

  // Every unacknowledged result with a sequence greater than `after`, in journal order.
  std::vector<JournalEntry> Unacknowledged(std::uint64_t after = 0) const;
  std::uint64_t last_sequence() const;
  // Identifies this journal file (its "H" line): sequences are only comparable within one journal id.
  std::string id() const;

 private:
  struct Reception {
    interface::CommandId command_id = 0;
    double received_unix_s = 0.0;
  };
  bool Replay(const std::string& path, std::size_t* dropped, off_t* complete_bytes, std::string* why);
  bool ReplayRecord(const std::string& line, const std::string& where, std::size_t* dropped,
                    std::string* why);
  void SettleReception(interface::CommandId command_id);
  bool Compact(std::string* why);
  bool FlushLocked();
  bool WriteWhole(const std::string& line);
  JournalHealth HealthLocked() const;

  mutable std::mutex mutex_;
  std::string path_;
  std::string id_;
  int fd_ = -1;
  off_t good_bytes_ = 0;        // the file's length up to the end of its last complete record
  bool must_truncate_ = false;  // a failed write could not be cut off yet
  std::uint64_t last_sequence_ = 0;
  std::vector<JournalEntry> pending_;  // unacknowledged results, in order
  std::vector<Reception> open_;        // receptions without a result yet, in order
  std::vector<InterruptedCommand> interrupted_;
  std::deque<std::string> unwritten_;  // records (without '\n') waiting for the disk, in order
  std::string failure_;
};

}  // namespace hcm::transport
