// Strict JSON input for every hmdsim file format: parse errors, duplicate keys, unknown keys, wrong
// types and bad values become hmd::InputError naming file:line:column and the JSON pointer.
#pragma once

#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "hmd/core/error.hpp"

namespace hmd::core {

class JsonDocument {
 public:
  /// Reads and parses a file; a missing/unreadable file, a syntax error or a duplicate key throws.
  static JsonDocument from_file(const std::string& path);
  /// Parses text; `name` stands in for the file name in messages.
  static JsonDocument from_text(const std::string& text, const std::string& name);

  const nlohmann::json& root() const { return root_; }
  const std::string& file() const { return file_; }
  /// File, line and column of the value at `pointer` (of its key's value; unknown pointers: 0:0).
  SourceLocation locate(const std::string& pointer) const;
  /// Replaces or adds the member at `pointer` (its parent must exist). Errors about it, or anything
  /// inside it, name `origin` (e.g. "--set eye.yaw_deg=x") instead of a file position.
  void apply_override(const std::string& pointer, const nlohmann::json& value, const std::string& origin);
  /// Where the key of the member at `pointer` is written (for unknown-key errors).
  SourceLocation locate_key(const std::string& pointer) const;
  [[noreturn]] void fail(const std::string& pointer, const std::string& message) const;

 private:
  std::string file_;
  nlohmann::json root_;
  std::unordered_map<std::string, std::pair<int, int>> positions_;      // pointer -> (line, column) of value
  std::unordered_map<std::string, std::pair<int, int>> key_positions_;  // pointer -> (line, column) of key
  std::vector<std::pair<std::string, std::string>> overrides_;          // pointer, origin
  const std::string* override_origin(const std::string& pointer) const;
  void set_member(const std::string& pointer, const nlohmann::json& value, const std::string& origin);
};

/// Reads one JSON object field by field. Every key must be read (or listed as ignorable) before
/// finish(), which rejects the rest as unknown keys.
class ObjectReader {
 public:
  /// Fails unless the value at `pointer` is an object.
  ObjectReader(const JsonDocument& doc, const std::string& pointer);

  const JsonDocument& doc() const { return doc_; }
  std::string child(const std::string& key) const;  ///< the pointer of a member
  bool has(const std::string& key) const;

  double number(const std::string& key);  ///< required finite number
  double number_or(const std::string& key, double fallback);
  int integer_or(const std::string& key, int fallback);
  std::string string(const std::string& key);
  std::string string_or(const std::string& key, const std::string& fallback);
  bool boolean_or(const std::string& key, bool fallback);
  std::vector<double> numbers(const std::string& key);  ///< required array of finite numbers
  /// Marks the key read and returns its raw value (for members that are objects, arrays or unions).
  const nlohmann::json& value(const std::string& key);
  /// The keys present, in file order, marking none read.
  std::vector<std::string> keys() const;

  [[noreturn]] void fail(const std::string& key, const std::string& message) const;
  /// Throws on the first key that was not read.
  void finish() const;

 private:
  const nlohmann::json& required(const std::string& key);
  const JsonDocument& doc_;
  const nlohmann::json& object_;
  std::string pointer_;
  std::set<std::string> read_;
};

/// A user string as a JSON string literal (quotes, escapes, invalid UTF-8 replaced): safe to put in a
/// one-line message whatever it contains.
std::string quoted(const std::string& text);
/// A number as people write it in messages (6 significant digits: "7.8", "2.76e-33").
std::string format_number(double x);
/// `text` with line breaks replaced by spaces.
std::string quoted_line(const std::string& text);
/// Escapes a key for a JSON pointer (RFC 6901: "~" -> "~0", "/" -> "~1").
std::string escape_pointer_token(const std::string& key);
/// The JSON type name of a value, for messages ("a string", "an array", ...).
std::string describe_type(const nlohmann::json& value);

}  // namespace hmd::core
