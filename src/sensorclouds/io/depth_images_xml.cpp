// read_intrinsics_xml: PCL's image grabber writes one small XML file per frame with two top-level
// elements, <rgb> and <depth> (so the file is not a single-rooted document), each holding the
// camera's focal lengths and principal point as text. A tiny dedicated parser suffices: elements,
// text, comments, declarations; attributes are skipped, entities are not expanded.
#include <charconv>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "sensorclouds/io/depth_images_detail.hpp"

namespace sc::io {
namespace {

using detail::cat;
using detail::FormatError;
using detail::in_quotes;

struct XmlElement {
  std::string name;
  std::size_t line = 0;
  std::size_t parent = 0;  // index into the element list; 0 for top-level elements
  std::size_t depth = 0;   // 1 for top-level elements
  std::string text;        // character data directly inside, concatenated
};

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n';
}

std::string_view trim(std::string_view text) {
  while (!text.empty() && is_space(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_space(text.back())) text.remove_suffix(1);
  return text;
}

class XmlParser {
 public:
  explicit XmlParser(std::string_view text) : text_(text) {
    elements_.push_back({"", 0, 0, 0, {}});  // the document itself
  }

  std::vector<XmlElement> run() {
    while (pos_ < text_.size()) {
      if (text_[pos_] != '<') {
        character_data();
      } else if (starts_with("<?")) {
        skip_past("?>", "declaration");
      } else if (starts_with("<!--")) {
        skip_past("-->", "comment");
      } else if (starts_with("<!")) {
        skip_past(">", "markup declaration");
      } else if (starts_with("</")) {
        end_tag();
      } else {
        start_tag();
      }
    }
    if (open_.size() > 0) {
      const XmlElement& element = elements_[open_.back()];
      throw FormatError(cat("element <", element.name, "> is never closed"), element.line);
    }
    return std::move(elements_);
  }

 private:
  bool starts_with(std::string_view prefix) const { return text_.substr(pos_).starts_with(prefix); }

  // Moves to pos, counting the lines passed.
  void advance_to(std::size_t pos) {
    for (; pos_ < pos && pos_ < text_.size(); ++pos_) {
      line_ += text_[pos_] == '\n' ? 1 : 0;
    }
  }

  void skip_past(std::string_view end, std::string_view what) {
    const std::size_t at = text_.find(end, pos_);
    if (at == std::string_view::npos) {
      throw FormatError(cat("unterminated ", what), line_);
    }
    advance_to(at + end.size());
  }

  void character_data() {
    const std::size_t start = pos_;
    const std::size_t line = line_;
    advance_to(std::min(text_.find('<', pos_), text_.size()));
    const std::string_view data = text_.substr(start, pos_ - start);
    if (open_.empty()) {
      if (!trim(data).empty()) {
        throw FormatError(cat("text ", in_quotes(trim(data)), " outside any element"), line);
      }
      return;
    }
    elements_[open_.back()].text.append(data);
  }

  std::string_view tag_name(std::size_t from) const {
    std::size_t end = from;
    while (end < text_.size() && !is_space(text_[end]) && text_[end] != '>' && text_[end] != '/') {
      ++end;
    }
    return text_.substr(from, end - from);
  }

  // The position of the '>' closing the tag at pos_, skipping quoted attribute values.
  std::size_t tag_end() const {
    char quote = 0;
    for (std::size_t i = pos_ + 1; i < text_.size(); ++i) {
      const char c = text_[i];
      if (quote != 0) {
        quote = c == quote ? 0 : quote;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '<') {
        break;
      } else if (c == '>') {
        return i;
      }
    }
    throw FormatError("unterminated tag", line_);
  }

  void start_tag() {
    const std::string_view name = tag_name(pos_ + 1);
    if (name.empty()) {
      throw FormatError("tag without a name", line_);
    }
    const std::size_t end = tag_end();
    const bool self_closing = text_[end - 1] == '/';
    const std::size_t parent = open_.empty() ? 0 : open_.back();
    elements_.push_back({std::string(name), line_, parent, open_.size() + 1, {}});
    if (!self_closing) {
      open_.push_back(elements_.size() - 1);
    }
    advance_to(end + 1);
  }

  void end_tag() {
    const std::string_view name = tag_name(pos_ + 2);
    const std::size_t end = tag_end();
    if (open_.empty()) {
      throw FormatError(cat("closing tag </", name, "> without an open element"), line_);
    }
    const XmlElement& open = elements_[open_.back()];
    if (open.name != name) {
      throw FormatError(cat("closing tag </", name, "> does not match <", open.name,
                            "> opened on line ", open.line),
                        line_);
    }
    open_.pop_back();
    advance_to(end + 1);
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
  std::vector<XmlElement> elements_;
  std::vector<std::size_t> open_;
};

double number_of(const XmlElement& element) {
  const std::string_view text = trim(element.text);
  double value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc{} || end != text.data() + text.size() ||
      !std::isfinite(value)) {
    throw FormatError(
        cat("<", element.name, "> value ", in_quotes(text), " is not a finite number"),
        element.line);
  }
  return value;
}

std::uint32_t size_of(const XmlElement& element) {
  const std::string_view text = trim(element.text);
  std::uint32_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc{} || end != text.data() + text.size() || value == 0) {
    throw FormatError(cat("<", element.name, "> value ", in_quotes(text),
                          " is not a positive 32-bit whole number"),
                      element.line);
  }
  return value;
}

PinholeIntrinsics parse_intrinsics(std::string_view text, std::string_view section_name) {
  const std::vector<XmlElement> elements = XmlParser(text).run();
  std::optional<std::size_t> section;
  for (std::size_t i = 1; i < elements.size(); ++i) {
    if (elements[i].name == section_name) {
      if (section) {
        throw FormatError(cat("duplicate <", section_name, "> section (first on line ",
                              elements[*section].line, ")"),
                          elements[i].line);
      }
      section = i;
    }
  }
  if (!section) {
    throw FormatError(cat("no <", section_name, "> section"));
  }
  const auto child = [&](std::string_view name) -> const XmlElement* {
    const XmlElement* found = nullptr;
    for (std::size_t i = *section + 1; i < elements.size(); ++i) {
      if (elements[i].parent != *section || elements[i].name != name) {
        continue;
      }
      if (found != nullptr) {
        throw FormatError(
            cat("duplicate <", name, "> in <", section_name, "> (first on line ", found->line, ")"),
            elements[i].line);
      }
      found = &elements[i];
    }
    return found;
  };
  const auto required = [&](std::string_view name) -> const XmlElement& {
    const XmlElement* found = child(name);
    if (found == nullptr) {
      throw FormatError(cat("<", section_name, "> has no <", name, ">"), elements[*section].line);
    }
    return *found;
  };
  const auto positive = [&](std::string_view name) {
    const XmlElement& element = required(name);
    const double value = number_of(element);
    if (value <= 0) {
      throw FormatError(cat("<", name, "> must be positive, not ", in_quotes(trim(element.text))),
                        element.line);
    }
    return value;
  };
  PinholeIntrinsics intrinsics;
  intrinsics.fx = positive("focal_length_x");
  intrinsics.fy = positive("focal_length_y");
  intrinsics.cx = number_of(required("principal_point_x"));
  intrinsics.cy = number_of(required("principal_point_y"));
  if (const XmlElement* scale = child("z_multiplication_factor")) {
    intrinsics.depth_scale_m = number_of(*scale);
    if (intrinsics.depth_scale_m <= 0) {
      throw FormatError(
          cat("<z_multiplication_factor> must be positive, not ", in_quotes(trim(scale->text))),
          scale->line);
    }
  }
  const XmlElement* width = child("width");
  const XmlElement* height = child("height");
  if ((width == nullptr) != (height == nullptr)) {
    throw FormatError(cat("<", section_name, "> states only one of <width> and <height>"),
                      elements[*section].line);
  }
  if (width != nullptr) {
    intrinsics.width = size_of(*width);
    intrinsics.height = size_of(*height);
  }
  return intrinsics;
}

}  // namespace

PinholeIntrinsics read_intrinsics_xml(const std::filesystem::path& path,
                                      IntrinsicsSection section) {
  const std::string text = detail::read_regular_file(path, "an intrinsics XML file");
  try {
    return parse_intrinsics(text, section == IntrinsicsSection::kDepth ? "depth" : "rgb");
  } catch (const FormatError& error) {
    throw FileError(path, error.line(), error.what());
  }
}

}  // namespace sc::io
