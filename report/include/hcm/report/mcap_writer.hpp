// McapWriter: writes an MCAP file (https://mcap.dev/spec, format version 0), the recording format that
// Foxglove and the ROS 2 tools open.
//
// Layout written: magic, Header, data section of Chunks (zstd-compressed by default) (each followed by its
// Message Index records), Data End (with the data section's CRC-32), then the summary section: Schemas,
// Channels, Statistics, Chunk Indexes, Metadata Indexes, and Summary Offsets for each group, Footer, magic.
// With the chunk and message indexes a reader seeks to any time without reading the whole file (Foxglove's
// indexed reader does). Schema and Channel records are also written into the chunk in which they are first
// used, so a streaming reader sees them before their messages.
//
// Times are nanoseconds on the recorder's clock (log_time = publish_time). Messages may arrive out of time
// order; each chunk's index records their times as given. Not thread-safe: callers serialise.
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace hcm::report {

class McapWriter {
 public:
  struct Options {
    std::string profile;                        // the Header's profile ("" = none)
    std::string library = "hcm";                // the Header's library
    std::size_t chunk_size = 4u * 1024 * 1024;  // bytes of records after which a chunk is closed
    // Chunk compression: "zstd" (level zstd_level) or "" (none). Foxglove and @mcap/core (with a zstd
    // decompressor) read both.
    std::string compression = "zstd";
    int zstd_level = 3;
  };
  // Opens `path` for writing and writes the magic and the Header. Throws std::runtime_error
  // "cannot write '<path>': <reason>".
  McapWriter(const std::string& path, Options options);
  ~McapWriter();  // Close()s, swallowing errors (call Close() to see them)
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // A schema (encoding e.g. "jsonschema", data its text); ids start at 1. Throws std::logic_error after
  // Close().
  std::uint16_t AddSchema(const std::string& name, const std::string& encoding, std::string_view data);
  // A channel on `schema_id` (0: schemaless) with `message_encoding` (e.g. "json"); ids start at 0. Throws
  // std::invalid_argument for an unknown schema id, std::logic_error after Close().
  std::uint16_t AddChannel(std::uint16_t schema_id, const std::string& topic,
                           const std::string& message_encoding,
                           const std::map<std::string, std::string>& metadata = {});
  // One message. Throws std::invalid_argument for an unknown channel, std::logic_error after Close().
  void Write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::string_view data);
  // A Metadata record (name → key/value pairs), written into the data section and indexed in the summary.
  void AddMetadata(const std::string& name, const std::map<std::string, std::string>& values);
  // Writes the last chunk, the summary and the footer; later calls do nothing. Throws std::runtime_error when
  // the file cannot be written.
  void Close();

  std::uint64_t message_count() const { return message_count_; }

 private:
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length, message_index_length, records_size, compressed_size;
    std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  };
  struct Channel {
    std::uint16_t schema_id;
    std::string record;  // the Channel record's content
    std::uint64_t count = 0;
  };
  void FlushChunk();
  void Emit(std::uint8_t opcode, std::string_view content);  // a record into the file
  void CheckOpen(const char* what) const;

  std::string path_;
  Options options_;
  std::ofstream out_;
  std::uint64_t offset_ = 0;    // bytes written so far
  std::uint32_t data_crc_ = 0;  // CRC-32 of everything written so far
  bool closed_ = false;
  bool in_summary_ = false;  // Emit() also accumulates summary_crc_
  std::uint32_t summary_crc_ = 0;
  std::vector<std::string> schemas_;  // Schema record contents; id = index + 1
  std::vector<Channel> channels_;     // id = index
  // The open chunk: its records, which schemas/channels it has defined, its messages' index entries.
  std::string chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_messages_;
  std::vector<bool> schema_in_file_, channel_in_file_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<std::pair<std::string, std::pair<std::uint64_t, std::uint64_t>>>
      metadata_;  // name, offset, len
  std::uint64_t message_count_ = 0, message_start_ = 0, message_end_ = 0;
};

}  // namespace hcm::report
