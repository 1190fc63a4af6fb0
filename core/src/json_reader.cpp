#include "hmd/core/json_reader.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "hmd/core/text.hpp"

namespace hmd::core {
namespace {

/// Walks already-valid JSON text and records where each value starts, keyed by JSON pointer.
/// nlohmann::json keeps no positions and silently keeps the last of duplicate keys; this pass adds both.
class PositionIndexer {
 public:
  using Positions = std::unordered_map<std::string, std::pair<int, int>>;
  PositionIndexer(const std::string& text, const std::string& file, Positions& values, Positions& keys)
      : text_(text), file_(file), out_(values), keys_(keys) {}

  void run() {
    skip_ws();
    value("");
  }

 private:
  void advance() {
    if (text_[pos_] == '\n') {
      ++line_;
      column_ = 1;
    } else if ((static_cast<unsigned char>(text_[pos_]) & 0xC0) != 0x80) {
      ++column_;  // count code points, not UTF-8 continuation bytes
    }
    ++pos_;
  }
  void skip_ws() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) advance();
  }
  unsigned hex4() {
    unsigned v = 0;
    for (int i = 0; i < 4; ++i) {
      advance();
      const char h = text_[pos_];
      v = v * 16 + static_cast<unsigned>(
                       std::isdigit(static_cast<unsigned char>(h)) ? h - '0' : (std::tolower(h) - 'a' + 10));
    }
    return v;
  }
  /// At the 'u' of "\uXXXX": decodes it (and a following low surrogate) and leaves pos_ after it.
  unsigned read_escaped_code_point() {
    unsigned cp = hex4();
    advance();
    if (cp >= 0xD800 && cp < 0xDC00 && text_[pos_] == '\\' && text_[pos_ + 1] == 'u') {
      advance();
      const unsigned low = hex4();
      advance();
      cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
    }
    return cp;
  }
  static void append_utf8(std::string& s, unsigned cp) {
    if (cp < 0x80) {
      s += static_cast<char>(cp);
    } else if (cp < 0x800) {
      s += static_cast<char>(0xC0 | (cp >> 6));
      s += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      s += static_cast<char>(0xE0 | (cp >> 12));
      s += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      s += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      s += static_cast<char>(0xF0 | (cp >> 18));
      s += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      s += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      s += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }
  std::string string_token() {
    std::string s;
    advance();  // opening quote
    while (text_[pos_] != '"') {
      if (text_[pos_] == '\\') {
        advance();
        const char e = text_[pos_];
        switch (e) {
          case 'n':
            s += '\n';
            break;
          case 't':
            s += '\t';
            break;
          case 'r':
            s += '\r';
            break;
          case 'b':
            s += '\b';
            break;
          case 'f':
            s += '\f';
            break;
          case 'u':
            append_utf8(s, read_escaped_code_point());
            continue;  // read_escaped_code_point() consumed the digits
          default:
            s += e;
        }
      } else {
        s += text_[pos_];
      }
      advance();
    }
    advance();  // closing quote
    return s;
  }
  void value(const std::string& pointer) {
    out_.emplace(pointer, std::make_pair(line_, column_));
    const char c = text_[pos_];
    if (c == '{') {
      advance();
      std::set<std::string> seen;
      skip_ws();
      while (text_[pos_] != '}') {
        const int key_line = line_, key_column = column_;
        const std::string key = string_token();
        const std::string child = pointer + "/" + escape_pointer_token(key);
        if (!seen.insert(key).second)
          throw InputError(SourceLocation{file_, key_line, key_column, child},
                           "duplicate key " + quoted(key));
        keys_.emplace(child, std::make_pair(key_line, key_column));
        skip_ws();
        advance();  // ':'
        skip_ws();
        value(child);
        skip_ws();
        if (text_[pos_] == ',') {
          advance();
          skip_ws();
        }
      }
      advance();
    } else if (c == '[') {
      advance();
      skip_ws();
      for (int index = 0; text_[pos_] != ']'; ++index) {
        value(pointer + "/" + std::to_string(index));
        skip_ws();
        if (text_[pos_] == ',') {
          advance();
          skip_ws();
        }
      }
      advance();
    } else if (c == '"') {
      string_token();
    } else {
      while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_])) &&
             text_[pos_] != ',' && text_[pos_] != '}' && text_[pos_] != ']')
        advance();
    }
  }

  const std::string& text_;
  const std::string& file_;
  Positions& out_;
  Positions& keys_;
  size_t pos_ = 0;
  int line_ = 1, column_ = 1;
};

/// Deepest nesting accepted; deeper documents are rejected before parsing (no hmdsim file needs 10).
constexpr int kMaxDepth = 256;

std::pair<int, int> line_column_of_byte(const std::string& text, size_t byte);

/// A number literal too large for a double: its first byte and length.
struct Overflow {
  size_t byte = std::string::npos, length = 0;
};

/// A linear pass before parsing that needs no valid JSON: rejects nesting deeper than kMaxDepth at
/// its line:column, and finds the first number literal that overflows a double (the caller names
/// its field once the text has parsed).
Overflow prescan(const std::string& text, const std::string& file) {
  Overflow overflow;
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxDepth) {
        const auto [line, column] = line_column_of_byte(text, i);
        throw InputError(SourceLocation{file, line, column, ""},
                         "invalid JSON: nested deeper than " + std::to_string(kMaxDepth) + " levels");
      }
    } else if (c == ']' || c == '}') {
      --depth;
    } else if (c == '-' || std::isdigit(static_cast<unsigned char>(c))) {
      size_t end = i;
      while (end < text.size() && (std::isalnum(static_cast<unsigned char>(text[end])) || text[end] == '.' ||
                                   text[end] == '-' || text[end] == '+'))
        ++end;
      const std::string literal = text.substr(i, end - i);
      if (overflow.byte == std::string::npos && std::isinf(std::strtod(literal.c_str(), nullptr)))
        overflow = {i, literal.size()};
      i = end - 1;
    }
  }
  return overflow;
}

std::pair<int, int> line_column_of_byte(const std::string& text, size_t byte) {
  int line = 1, column = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) {
      ++column;
    }
  }
  return {line, column};
}

}  // namespace

std::string quoted(const std::string& text) {
  return nlohmann::json(text).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string format_number(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

std::string quoted_line(const std::string& text) {
  std::string out = text;
  for (char& c : out)
    if (c == '\n' || c == '\r') c = ' ';
  return out;
}

std::string escape_pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

std::string describe_type(const nlohmann::json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  return "an object";
}

JsonDocument JsonDocument::from_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(SourceLocation{path, 0, 0, ""}, "is a directory, not a file");
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    throw InputError(SourceLocation{path, 0, 0, ""}, "is not a regular file");
  constexpr std::uintmax_t kMaxBytes = 64u << 20;  // hmdsim's JSON files are kilobytes
  if (std::filesystem::is_regular_file(path, ec) && std::filesystem::file_size(path, ec) > kMaxBytes)
    throw InputError(SourceLocation{path, 0, 0, ""}, "is larger than 64 MiB; not an hmdsim file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(SourceLocation{path, 0, 0, ""}, "cannot open file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(SourceLocation{path, 0, 0, ""}, "cannot read file");
  return from_text(buffer.str(), path);
}

JsonDocument JsonDocument::from_text(const std::string& raw, const std::string& name) {
  // A UTF-8 byte-order mark is invisible: drop it so that columns on line 1 stay right.
  const std::string text = raw.rfind("\xEF\xBB\xBF", 0) == 0 ? raw.substr(3) : raw;
  const Overflow overflow = prescan(text, name);
  JsonDocument doc;
  doc.file_ = name;
  if (overflow.byte != std::string::npos) {
    // The literal becomes a 0 padded with spaces (every position stays), so that the rest parses
    // and the message can name the field as well as the line and column.
    const std::string literal = text.substr(overflow.byte, overflow.length);
    std::string readable = text;
    readable.replace(overflow.byte, overflow.length, "0" + std::string(overflow.length - 1, ' '));
    const auto [line, column] = line_column_of_byte(text, overflow.byte);
    std::string pointer;
    try {
      JsonDocument parsed = from_text(readable, name);
      for (const auto& [p, at] : parsed.positions_)
        if (at == std::make_pair(line, column)) pointer = p;
    } catch (const InputError&) {
      // Invalid elsewhere too: the overflow, found first, is reported without its field.
    }
    throw InputError(SourceLocation{name, line, column, pointer},
                     "number " + literal + " is out of range (too large for a double)");
  }
  try {
    doc.root_ = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // parse_error::byte is the 1-based index of the last byte read; report the position of that byte.
    const auto* parse = dynamic_cast<const nlohmann::json::parse_error*>(&e);
    const size_t byte = parse && parse->byte > 0 ? parse->byte - 1 : 0;
    const auto [line, column] = line_column_of_byte(text, byte);
    std::string what = e.what();
    const auto at = what.find("syntax error");
    if (at != std::string::npos) what = what.substr(at);
    throw InputError(SourceLocation{name, line, column, ""}, "invalid JSON: " + quoted_line(what));
  }
  PositionIndexer(text, name, doc.positions_, doc.key_positions_).run();
  return doc;
}

const std::string* JsonDocument::override_origin(const std::string& pointer) const {
  for (auto it = overrides_.rbegin(); it != overrides_.rend(); ++it) {
    const std::string& p = it->first;
    const auto inside = [](const std::string& outer, const std::string& inner) {
      return inner.size() > outer.size() && inner.compare(0, outer.size(), outer) == 0 &&
             inner[outer.size()] == '/';
    };
    // The override itself, a field inside it, or the array one element of which it replaced (an
    // error about a whole vector) come from the override.
    const bool element_of = !pointer.empty() && p.rfind('/') == pointer.size() && inside(pointer, p) &&
                            root_.contains(nlohmann::json::json_pointer(pointer)) &&
                            root_.at(nlohmann::json::json_pointer(pointer)).is_array();
    if (pointer == p || inside(p, pointer) || element_of) return &it->second;
  }
  return nullptr;
}

void JsonDocument::apply_override(const std::string& pointer, const nlohmann::json& value,
                                  const std::string& origin) {
  if (pointer.empty() || pointer[0] != '/') throw InputError(origin + ": name a field, e.g. eye.yaw_deg=10");
  // Array indices: digits, no leading zero, at most 9 of them (RFC 6901 and a sane size).
  for (size_t at = 1; at <= pointer.size();) {
    const size_t end = std::min(pointer.find('/', at), pointer.size());
    const std::string token = pointer.substr(at, end - at);
    if (token.empty()) throw InputError(origin + ": empty key in the path");
    const bool digits = token.find_first_not_of("0123456789") == std::string::npos;
    if (digits && ((token.size() > 1 && token[0] == '0') || token.size() > 9))
      throw InputError(origin + ": " + core::quoted(token) + " is not a valid array index");
    at = end + 1;
  }
  try {
    set_member(pointer, value, origin);
  } catch (const nlohmann::json::exception&) {
    throw InputError(origin + ": " + pointer + " is not a field that can be set in " + file_);
  }
  overrides_.emplace_back(pointer, origin);
}

void JsonDocument::set_member(const std::string& pointer, const nlohmann::json& value,
                              const std::string& origin) {
  const nlohmann::json::json_pointer target(pointer);
  const nlohmann::json::json_pointer parent = target.parent_pointer();
  if (!root_.contains(parent))
    throw InputError(origin + ": " + parent.to_string() + " does not exist in " + file_);
  nlohmann::json& container = root_[parent];
  if (container.is_array()) {
    const std::string& last = target.back();
    const bool index = !last.empty() && last.find_first_not_of("0123456789") == std::string::npos;
    if (!index || std::stoul(last) >= container.size())
      throw InputError(origin + ": " + pointer + " is not an element of the array " + parent.to_string());
  } else if (!container.is_object()) {
    throw InputError(origin + ": " + parent.to_string() + " is " + describe_type(container) +
                     ", not an object");
  }
  root_[target] = value;
}

SourceLocation JsonDocument::locate(const std::string& pointer) const {
  if (const std::string* origin = override_origin(pointer)) return SourceLocation{*origin, 0, 0, pointer};
  const auto it = positions_.find(pointer);
  if (it == positions_.end()) return SourceLocation{file_, 0, 0, pointer};
  return SourceLocation{file_, it->second.first, it->second.second, pointer.empty() ? "/" : pointer};
}

SourceLocation JsonDocument::locate_key(const std::string& pointer) const {
  if (const std::string* origin = override_origin(pointer)) return SourceLocation{*origin, 0, 0, pointer};
  const auto it = key_positions_.find(pointer);
  if (it == key_positions_.end()) return locate(pointer);
  return SourceLocation{file_, it->second.first, it->second.second, pointer};
}

void JsonDocument::fail(const std::string& pointer, const std::string& message) const {
  throw InputError(locate(pointer), message);
}

ObjectReader::ObjectReader(const JsonDocument& doc, const std::string& pointer)
    : doc_(doc), object_(doc.root().at(nlohmann::json::json_pointer(pointer))), pointer_(pointer) {
  if (!object_.is_object()) doc_.fail(pointer_, "expected an object, found " + describe_type(object_));
}

std::string ObjectReader::child(const std::string& key) const {
  return pointer_ + "/" + escape_pointer_token(key);
}

bool ObjectReader::has(const std::string& key) const {
  return object_.contains(key);
}

void ObjectReader::fail(const std::string& key, const std::string& message) const {
  doc_.fail(key.empty() ? pointer_ : child(key), message);
}

const nlohmann::json& ObjectReader::required(const std::string& key) {
  if (!object_.contains(key)) doc_.fail(pointer_, "missing required field " + quoted(key));
  read_.insert(key);
  return object_.at(key);
}

const nlohmann::json& ObjectReader::value(const std::string& key) {
  return required(key);
}

double ObjectReader::number(const std::string& key) {
  const nlohmann::json& v = required(key);
  if (!v.is_number()) fail(key, "expected a number, found " + describe_type(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(key, "expected a finite number");
  return x;
}

double ObjectReader::number_or(const std::string& key, double fallback) {
  return has(key) ? number(key) : fallback;
}

int ObjectReader::integer_or(const std::string& key, int fallback) {
  if (!has(key)) return fallback;
  const nlohmann::json& v = required(key);
  if (!v.is_number_integer()) fail(key, "expected an integer, found " + describe_type(v));
  const bool out_of_range = v.is_number_unsigned()
                                ? v.get<std::uint64_t>() > INT32_MAX
                                : (v.get<std::int64_t>() < INT32_MIN || v.get<std::int64_t>() > INT32_MAX);
  if (out_of_range) fail(key, "integer out of range");
  return v.get<int>();
}

std::string ObjectReader::string(const std::string& key) {
  const nlohmann::json& v = required(key);
  if (!v.is_string()) fail(key, "expected a string, found " + describe_type(v));
  if (!is_printable_text(v.get<std::string>()))
    fail(key, "contains a control character (" + quoted(v.get<std::string>()) + "); hmdsim's strings are printable text");
  return v.get<std::string>();
}

std::string ObjectReader::string_or(const std::string& key, const std::string& fallback) {
  return has(key) ? string(key) : fallback;
}

bool ObjectReader::boolean_or(const std::string& key, bool fallback) {
  if (!has(key)) return fallback;
  const nlohmann::json& v = required(key);
  if (!v.is_boolean()) fail(key, "expected true or false, found " + describe_type(v));
  return v.get<bool>();
}

std::vector<double> ObjectReader::numbers(const std::string& key) {
  const nlohmann::json& v = required(key);
  if (!v.is_array()) fail(key, "expected an array of numbers, found " + describe_type(v));
  std::vector<double> out;
  for (size_t i = 0; i < v.size(); ++i) {
    const std::string at = child(key) + "/" + std::to_string(i);
    if (!v[i].is_number()) doc_.fail(at, "expected a number, found " + describe_type(v[i]));
    out.push_back(v[i].get<double>());
    if (!std::isfinite(out.back())) doc_.fail(at, "expected a finite number");
  }
  return out;
}

std::vector<std::string> ObjectReader::keys() const {
  std::vector<std::string> out;
  for (const auto& item : object_.items()) out.push_back(item.key());
  std::sort(out.begin(), out.end(), [&](const std::string& a, const std::string& b) {
    const SourceLocation la = doc_.locate(child(a)), lb = doc_.locate(child(b));
    return std::tie(la.line, la.column) < std::tie(lb.line, lb.column);
  });
  return out;
}

void ObjectReader::finish() const {
  for (const std::string& key : keys())
    if (!read_.count(key)) throw InputError(doc_.locate_key(child(key)), "unknown key " + quoted(key));
}

}  // namespace hmd::core
