// FrameLogWriter / FrameLogReader: frames as binary PCD files plus a CSV index.
#include "sensorclouds/io/frame_log.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <map>
#include <stdexcept>
#include <system_error>

#include "sensorclouds/io/ply_detail.hpp"  // cat, in_quotes, read_regular_file

namespace sc::io {
namespace {

namespace fs = std::filesystem;
using detail::cat;
using detail::in_quotes;

constexpr std::string_view kIndexName = "index.csv";
constexpr std::string_view kIndexHeader = "device,sequence,stamp_s,file";
constexpr int kSequenceDigits = 20;  // every u64

struct PcdLayout {
  PcdType type;
  std::size_t size;
  std::size_t count;
};

PcdLayout pcd_layout(ColumnType type) {
  switch (type) {
    case ColumnType::f32:
      return {PcdType::kFloat, 4, 1};
    case ColumnType::f64:
      return {PcdType::kFloat, 8, 1};
    case ColumnType::i32:
      return {PcdType::kSigned, 4, 1};
    case ColumnType::u8:
      return {PcdType::kUnsigned, 1, 1};
    case ColumnType::u16:
      return {PcdType::kUnsigned, 2, 1};
    case ColumnType::u32:
      return {PcdType::kUnsigned, 4, 1};
    case ColumnType::vec3f:
      break;
  }
  return {PcdType::kFloat, 4, 3};
}

std::optional<ColumnType> column_type_of(const PcdField& field) {
  static constexpr std::array kTypes = {ColumnType::f32,  ColumnType::f64, ColumnType::i32,
                                        ColumnType::u8,   ColumnType::u16, ColumnType::u32,
                                        ColumnType::vec3f};
  for (const ColumnType type : kTypes) {
    const PcdLayout layout = pcd_layout(type);
    if (field.type == layout.type && field.size == layout.size && field.count == layout.count) {
      return type;
    }
  }
  return std::nullopt;
}

bool valid_device(std::string_view device) {
  const bool clean = std::all_of(device.begin(), device.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
  return clean && !device.empty() && device != "." && device != "..";
}

void check_frame(const LoggedFrame& frame) {
  if (!valid_device(frame.device)) {
    throw std::invalid_argument(
        cat("frame log device name ", in_quotes(frame.device),
            " must be non-empty letters, digits, '_', '-' or '.' (not '.' or '..')"));
  }
  if (!std::isfinite(frame.stamp_s)) {
    throw std::invalid_argument(cat("frame ", frame.sequence, " of device ",
                                    in_quotes(frame.device), " has a non-finite stamp"));
  }
  if (frame.height == 0) {
    throw std::invalid_argument("frame height must be at least 1 (1 for unorganized frames)");
  }
  if (frame.columns.empty()) {
    throw std::invalid_argument(
        cat("frame ", frame.sequence, " of device ", in_quotes(frame.device), " has no columns"));
  }
  const std::size_t values = std::size_t{frame.width} * frame.height;
  for (std::size_t i = 0; i < frame.columns.size(); ++i) {
    const LoggedColumn& column = frame.columns[i];
    const bool clean = !column.name.empty() && column.name != "_" &&
                       std::all_of(column.name.begin(), column.name.end(), [](char c) {
                         const auto byte = static_cast<unsigned char>(c);
                         return byte > 0x20 && byte != 0x7f && c != '#';
                       });
    if (!clean) {
      throw std::invalid_argument(
          cat("column name ", in_quotes(column.name),
              " must be non-empty, not '_', without whitespace, '#' or control characters"));
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (frame.columns[j].name == column.name) {
        throw std::invalid_argument(cat("duplicate column ", in_quotes(column.name)));
      }
    }
    if (column.data.size() != values * column_type_size(column.type)) {
      throw std::invalid_argument(cat(
          "column ", in_quotes(column.name), " has ", column.data.size(), " bytes; ", frame.width,
          " x ", frame.height, " values need ", values * column_type_size(column.type)));
    }
  }
}

PcdCloud to_cloud(const LoggedFrame& frame) {
  PcdCloud cloud(frame.width, frame.height);
  for (const LoggedColumn& column : frame.columns) {
    const PcdLayout layout = pcd_layout(column.type);
    cloud.add_column(PcdField{column.name, layout.type, layout.size, layout.count, column.data});
  }
  return cloud;
}

std::string format_stamp(double stamp_s) {
  std::array<char, 64> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), stamp_s,
                                    std::chars_format::general, 17);
  return std::string(buffer.data(), result.ptr);
}

std::vector<std::string_view> split_commas(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma == std::string_view::npos ? comma : comma - start));
    if (comma == std::string_view::npos) {
      return fields;
    }
    start = comma + 1;
  }
}

}  // namespace

std::size_t column_type_size(ColumnType type) noexcept {
  const PcdLayout layout = pcd_layout(type);
  return layout.size * layout.count;
}

fs::path frame_log_file(const std::string& device, std::uint64_t sequence) {
  std::string digits = std::to_string(sequence);
  digits.insert(0, kSequenceDigits - digits.size(), '0');
  digits.append(".pcd");
  return fs::path(device) / digits;
}

FrameLogWriter::FrameLogWriter(fs::path dir) : dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) {
    throw FileError(dir_, cat("cannot create the log folder: ", ec.message()));
  }
  const fs::path index = dir_ / kIndexName;
  if (fs::exists(index, ec)) {
    throw FileError(index, "already exists: the folder holds a frame log");
  }
  index_.open(index, std::ios::binary | std::ios::out | std::ios::trunc);
  index_ << kIndexHeader << '\n';
  index_.flush();
  if (!index_) {
    throw FileError(index, "cannot write the index");
  }
}

FrameLogWriter::~FrameLogWriter() {
  if (!closed_) {
    index_.close();  // a destructor cannot report; close() does
  }
}

void FrameLogWriter::write(const LoggedFrame& frame) {
  const fs::path index = dir_ / kIndexName;
  if (closed_) {
    throw FileError(index, "write after close");
  }
  check_frame(frame);
  if (written_.count({frame.device, frame.sequence}) != 0) {
    throw std::invalid_argument(cat("the frame log already holds frame ", frame.sequence,
                                    " of device ", in_quotes(frame.device)));
  }
  const fs::path file = frame_log_file(frame.device, frame.sequence);
  std::error_code ec;
  fs::create_directories(dir_ / frame.device, ec);
  if (ec) {
    throw FileError(dir_ / frame.device, cat("cannot create the device folder: ", ec.message()));
  }
  write_pcd(dir_ / file, to_cloud(frame), PcdEncoding::kBinary);
  std::string line = frame.device;
  line.append(cat(',', frame.sequence, ',')).append(format_stamp(frame.stamp_s));
  line.append(",").append(file.generic_string()).push_back('\n');
  index_ << line;
  index_.flush();
  if (!index_) {
    throw FileError(index, "cannot append to the index");
  }
  written_.insert({frame.device, frame.sequence});
}

void FrameLogWriter::close() {
  if (closed_) {
    return;
  }
  closed_ = true;
  index_.flush();
  const bool flushed = index_.good();
  index_.close();
  if (!flushed || index_.fail()) {
    throw FileError(dir_ / kIndexName, "cannot write the index");
  }
}

FrameLogReader::FrameLogReader(fs::path dir) : dir_(std::move(dir)) {
  const fs::path index = dir_ / kIndexName;
  const std::string text = detail::read_regular_file(index, "a frame log index");
  std::map<std::pair<std::string, std::uint64_t>, std::size_t> first_line;
  std::size_t pos = 0;
  std::size_t line_number = 0;
  while (pos < text.size()) {
    ++line_number;
    const std::size_t newline = text.find('\n', pos);
    std::string_view line = std::string_view(text).substr(
        pos, newline == std::string::npos ? std::string::npos : newline - pos);
    pos = newline == std::string::npos ? text.size() : newline + 1;
    if (!line.empty() && line.back() == '\r') {
      line.remove_suffix(1);
    }
    const auto fail = [&](const std::string& problem) {
      throw FileError(index, line_number, problem);
    };
    if (line_number == 1) {
      if (line != kIndexHeader) {
        fail(cat("the first line must be ", in_quotes(kIndexHeader), ", not ", in_quotes(line)));
      }
      continue;
    }
    if (line.empty()) {
      continue;
    }
    const std::vector<std::string_view> fields = split_commas(line);
    if (fields.size() != 4) {
      fail(cat("expected 4 comma-separated fields (", kIndexHeader, "), found ", fields.size()));
    }
    FrameLogEntry entry;
    entry.device = std::string(fields[0]);
    if (!valid_device(entry.device)) {
      fail(cat("invalid device name ", in_quotes(fields[0])));
    }
    const std::string_view sequence = fields[1];
    const auto [seq_end, seq_ec] =
        std::from_chars(sequence.data(), sequence.data() + sequence.size(), entry.sequence);
    if (sequence.empty() || seq_ec != std::errc{} || seq_end != sequence.data() + sequence.size()) {
      fail(cat("sequence ", in_quotes(sequence),
               seq_ec == std::errc::result_out_of_range ? " does not fit in 64 bits"
                                                        : " is not a whole number"));
    }
    const std::string_view stamp = fields[2];
    const auto [stamp_end, stamp_ec] =
        std::from_chars(stamp.data(), stamp.data() + stamp.size(), entry.stamp_s);
    if (stamp.empty() || stamp_ec != std::errc{} || stamp_end != stamp.data() + stamp.size() ||
        !std::isfinite(entry.stamp_s)) {
      fail(cat("stamp_s ", in_quotes(stamp), " is not a finite number"));
    }
    const fs::path expected = frame_log_file(entry.device, entry.sequence);
    if (fields[3] != expected.generic_string()) {
      fail(cat("file ", in_quotes(fields[3]), " does not match device ", in_quotes(fields[0]),
               " sequence ", entry.sequence, " (expected ", in_quotes(expected.generic_string()),
               ")"));
    }
    entry.file = expected;
    const auto [it, inserted] = first_line.try_emplace({entry.device, entry.sequence}, line_number);
    if (!inserted) {
      fail(cat("duplicate frame: device ", in_quotes(fields[0]), " sequence ", entry.sequence,
               " (first on line ", it->second, ")"));
    }
    entries_.push_back(std::move(entry));
  }
  if (line_number == 0) {
    throw FileError(index, "empty index: the first line must be the header");
  }
}

const FrameLogEntry& FrameLogReader::entry(std::size_t i) const {
  if (i >= entries_.size()) {
    throw std::out_of_range(cat("frame log entry ", i, " of ", entries_.size()));
  }
  return entries_[i];
}

LoggedFrame FrameLogReader::read(std::size_t i) const {
  const FrameLogEntry& index_entry = entry(i);
  const fs::path path = dir_ / index_entry.file;
  PcdCloud cloud = read_pcd(path);
  LoggedFrame frame;
  frame.device = index_entry.device;
  frame.sequence = index_entry.sequence;
  frame.stamp_s = index_entry.stamp_s;
  // read_pcd checks WIDTH and HEIGHT against 32 bits.
  frame.width = static_cast<std::uint32_t>(cloud.width());
  frame.height = static_cast<std::uint32_t>(cloud.height());
  for (const PcdField& field : cloud.fields()) {
    const std::optional<ColumnType> type = column_type_of(field);
    if (!type || field.name == "_") {
      throw FileError(path, cat("field ", in_quotes(field.name), " is ",
                                detail::type_name(field.type, field.size), " with COUNT ",
                                field.count, ", not a frame log column"));
    }
    frame.columns.push_back(LoggedColumn{field.name, *type, field.data});
  }
  if (frame.columns.empty()) {
    throw FileError(path, "the frame file has no fields");
  }
  return frame;
}

}  // namespace sc::io
