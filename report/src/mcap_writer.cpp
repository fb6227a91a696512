#include "hcm/report/mcap_writer.hpp"

#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace hcm::report {
namespace {

// Record opcodes of the MCAP specification.
enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};
constexpr char kMagic[] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

// Little-endian primitives and the MCAP string/bytes/map encodings.
template <class T>
void Put(std::string& s, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i)
    s.push_back(static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xff));
}
void PutString(std::string& s, std::string_view v) {
  Put<std::uint32_t>(s, static_cast<std::uint32_t>(v.size()));
  s.append(v);
}
void PutStringMap(std::string& s, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) PutString(body, k), PutString(body, v);
  PutString(s, body);
}
std::string Record(std::uint8_t opcode, std::string_view content) {
  std::string r;
  r.reserve(9 + content.size());
  Put<std::uint8_t>(r, opcode);
  Put<std::uint64_t>(r, content.size());
  r.append(content);
  return r;
}
std::uint32_t Crc(std::uint32_t crc, std::string_view bytes) {
  return static_cast<std::uint32_t>(
      crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size())));
}

}  // namespace

McapWriter::McapWriter(const std::string& path, Options options) : path_(path), options_(std::move(options)) {
  if (options_.compression != "" && options_.compression != "zstd")
    throw std::invalid_argument("McapWriter: compression '" + options_.compression +
                                "' is not supported (use \"zstd\" or \"\")");
  out_.open(path, std::ios::binary | std::ios::trunc);
  if (!out_) throw std::runtime_error("cannot write '" + path + "': the file cannot be created");
  const std::string magic(kMagic, sizeof(kMagic));
  out_.write(magic.data(), static_cast<std::streamsize>(magic.size()));
  offset_ = magic.size();
  data_crc_ = Crc(0, magic);
  std::string header;
  PutString(header, options_.profile);
  PutString(header, options_.library);
  Emit(kHeader, header);
}

McapWriter::~McapWriter() {
  try {
    Close();
  } catch (const std::exception&) {
    // Close() reports write errors to callers that ask; a destructor cannot.
  }
}

void McapWriter::CheckOpen(const char* what) const {
  if (closed_)
    throw std::logic_error(std::string("McapWriter::") + what + " after Close() ('" + path_ + "')");
}

void McapWriter::Emit(std::uint8_t opcode, std::string_view content) {
  const std::string r = Record(opcode, content);
  out_.write(r.data(), static_cast<std::streamsize>(r.size()));
  if (!out_) throw std::runtime_error("cannot write '" + path_ + "': write failed");
  offset_ += r.size();
  data_crc_ = Crc(data_crc_, r);
  if (in_summary_) summary_crc_ = Crc(summary_crc_, r);
}

std::uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                                    std::string_view data) {
  CheckOpen("AddSchema");
  if (schemas_.size() >= std::numeric_limits<std::uint16_t>::max() - 1)
    throw std::length_error("McapWriter: too many schemas");
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);
  std::string s;
  Put<std::uint16_t>(s, id);
  PutString(s, name);
  PutString(s, encoding);
  PutString(s, data);
  schemas_.push_back(std::move(s));
  schema_in_file_.push_back(false);
  return id;
}

std::uint16_t McapWriter::AddChannel(std::uint16_t schema_id, const std::string& topic,
                                     const std::string& message_encoding,
                                     const std::map<std::string, std::string>& metadata) {
  CheckOpen("AddChannel");
  if (schema_id > schemas_.size())
    throw std::invalid_argument("McapWriter::AddChannel: unknown schema id " + std::to_string(schema_id) +
                                " for topic '" + topic + "'");
  const auto id = static_cast<std::uint16_t>(channels_.size());
  std::string c;
  Put<std::uint16_t>(c, id);
  Put<std::uint16_t>(c, schema_id);
  PutString(c, topic);
  PutString(c, message_encoding);
  PutStringMap(c, metadata);
  channels_.push_back({schema_id, std::move(c), 0});
  channel_in_file_.push_back(false);
  return id;
}

void McapWriter::Write(std::uint16_t channel_id, std::uint64_t log_time_ns, std::string_view data) {
  CheckOpen("Write");
  if (channel_id >= channels_.size())
    throw std::invalid_argument("McapWriter::Write: unknown channel id " + std::to_string(channel_id));
  Channel& channel = channels_[channel_id];
  // Definitions first, inside the chunk, so that a streaming reader knows them before the message.
  if (channel.schema_id != 0 && !schema_in_file_[channel.schema_id - 1]) {
    chunk_ += Record(kSchema, schemas_[channel.schema_id - 1]);
    schema_in_file_[channel.schema_id - 1] = true;
  }
  if (!channel_in_file_[channel_id]) {
    chunk_ += Record(kChannel, channel.record);
    channel_in_file_[channel_id] = true;
  }
  if (chunk_messages_.empty()) chunk_start_ = chunk_end_ = log_time_ns;
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  chunk_messages_[channel_id].emplace_back(log_time_ns, chunk_.size());
  std::string m;
  Put<std::uint16_t>(m, channel_id);
  Put<std::uint32_t>(m, static_cast<std::uint32_t>(channel.count));
  Put<std::uint64_t>(m, log_time_ns);
  Put<std::uint64_t>(m, log_time_ns);
  m.append(data);
  chunk_ += Record(kMessage, m);
  ++channel.count;
  if (message_count_ == 0) message_start_ = message_end_ = log_time_ns;
  message_start_ = std::min(message_start_, log_time_ns);
  message_end_ = std::max(message_end_, log_time_ns);
  ++message_count_;
  if (chunk_.size() >= options_.chunk_size) FlushChunk();
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) return;
  ChunkIndex index{};
  index.start_time = chunk_start_;
  index.end_time = chunk_end_;
  index.offset = offset_;
  index.records_size = chunk_.size();
  std::string records;
  if (options_.compression == "zstd") {
    records.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n =
        ZSTD_compress(records.data(), records.size(), chunk_.data(), chunk_.size(), options_.zstd_level);
    if (ZSTD_isError(n))
      throw std::runtime_error("cannot write '" + path_ + "': zstd: " + ZSTD_getErrorName(n));
    records.resize(n);
  } else {
    records = chunk_;
  }
  index.compressed_size = records.size();
  std::string c;
  Put<std::uint64_t>(c, chunk_start_);
  Put<std::uint64_t>(c, chunk_end_);
  Put<std::uint64_t>(c, chunk_.size());
  Put<std::uint32_t>(c, Crc(0, chunk_));
  PutString(c, options_.compression);
  Put<std::uint64_t>(c, records.size());
  c += records;
  Emit(kChunk, c);
  index.length = offset_ - index.offset;
  const std::uint64_t indexes_start = offset_;
  for (auto& [channel, entries] : chunk_messages_) {
    std::stable_sort(entries.begin(), entries.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::string mi;
    Put<std::uint16_t>(mi, channel);
    Put<std::uint32_t>(mi, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, o] : entries) Put<std::uint64_t>(mi, t), Put<std::uint64_t>(mi, o);
    index.message_index_offsets[channel] = offset_;
    Emit(kMessageIndex, mi);
  }
  index.message_index_length = offset_ - indexes_start;
  chunk_indexes_.push_back(std::move(index));
  chunk_.clear();
  chunk_messages_.clear();
}

void McapWriter::AddMetadata(const std::string& name, const std::map<std::string, std::string>& values) {
  CheckOpen("AddMetadata");
  FlushChunk();  // a Metadata record stands in the data section, outside chunks
  std::string m;
  PutString(m, name);
  PutStringMap(m, values);
  const std::uint64_t at = offset_;
  Emit(kMetadata, m);
  metadata_.push_back({name, {at, offset_ - at}});
}

void McapWriter::Close() {
  if (closed_) return;
  closed_ = true;
  FlushChunk();
  std::string data_end;
  Put<std::uint32_t>(data_end, data_crc_);
  Emit(kDataEnd, data_end);

  // The summary section, group by group, each group's place kept for the Summary Offsets.
  const std::uint64_t summary_start = offset_;
  in_summary_ = true;
  std::vector<std::pair<std::uint8_t, std::pair<std::uint64_t, std::uint64_t>>> groups;
  auto group = [&](std::uint8_t opcode, const std::vector<std::string>& contents) {
    if (contents.empty()) return;
    const std::uint64_t at = offset_;
    for (const std::string& c : contents) Emit(opcode, c);
    groups.push_back({opcode, {at, offset_ - at}});
  };
  group(kSchema, schemas_);
  std::vector<std::string> channel_records;
  for (const Channel& c : channels_) channel_records.push_back(c.record);
  group(kChannel, channel_records);
  std::string stats;
  Put<std::uint64_t>(stats, message_count_);
  Put<std::uint16_t>(stats, static_cast<std::uint16_t>(schemas_.size()));
  Put<std::uint32_t>(stats, static_cast<std::uint32_t>(channels_.size()));
  Put<std::uint32_t>(stats, 0);  // attachments
  Put<std::uint32_t>(stats, static_cast<std::uint32_t>(metadata_.size()));
  Put<std::uint32_t>(stats, static_cast<std::uint32_t>(chunk_indexes_.size()));
  Put<std::uint64_t>(stats, message_start_);
  Put<std::uint64_t>(stats, message_end_);
  std::string counts;
  for (std::size_t i = 0; i < channels_.size(); ++i)
    Put<std::uint16_t>(counts, static_cast<std::uint16_t>(i)), Put<std::uint64_t>(counts, channels_[i].count);
  PutString(stats, counts);
  group(kStatistics, {stats});
  std::vector<std::string> chunk_records;
  for (const ChunkIndex& ci : chunk_indexes_) {
    std::string r;
    Put<std::uint64_t>(r, ci.start_time);
    Put<std::uint64_t>(r, ci.end_time);
    Put<std::uint64_t>(r, ci.offset);
    Put<std::uint64_t>(r, ci.length);
    std::string offsets;
    for (const auto& [ch, at] : ci.message_index_offsets)
      Put<std::uint16_t>(offsets, ch), Put<std::uint64_t>(offsets, at);
    PutString(r, offsets);
    Put<std::uint64_t>(r, ci.message_index_length);
    PutString(r, options_.compression);
    Put<std::uint64_t>(r, ci.compressed_size);
    Put<std::uint64_t>(r, ci.records_size);
    chunk_records.push_back(std::move(r));
  }
  group(kChunkIndex, chunk_records);
  std::vector<std::string> metadata_records;
  for (const auto& [name, place] : metadata_) {
    std::string r;
    Put<std::uint64_t>(r, place.first);
    Put<std::uint64_t>(r, place.second);
    PutString(r, name);
    metadata_records.push_back(std::move(r));
  }
  group(kMetadataIndex, metadata_records);
  const std::uint64_t summary_offset_start = offset_;
  for (const auto& [opcode, place] : groups) {
    std::string r;
    Put<std::uint8_t>(r, opcode);
    Put<std::uint64_t>(r, place.first);
    Put<std::uint64_t>(r, place.second);
    Emit(kSummaryOffset, r);
  }
  // Footer: its CRC covers the summary section and the footer's fields before the CRC itself.
  std::string footer;
  Put<std::uint64_t>(footer, summary_start);
  Put<std::uint64_t>(footer, summary_offset_start);
  std::string footer_head;
  Put<std::uint8_t>(footer_head, kFooter);
  Put<std::uint64_t>(footer_head, footer.size() + 4);
  Put<std::uint32_t>(footer, Crc(summary_crc_, footer_head + footer));
  Emit(kFooter, footer);
  const std::string magic(kMagic, sizeof(kMagic));
  out_.write(magic.data(), static_cast<std::streamsize>(magic.size()));
  out_.close();
  if (!out_) throw std::runtime_error("cannot write '" + path_ + "': closing failed");
}

}  // namespace hcm::report
