// Output files are written atomically: to a temporary name beside the target, then renamed, so a
// crash or an error never leaves a half-written file under the real name.
#pragma once

#include <fstream>
#include <string>

namespace hmd::core {

/// Writes `content` to `path` atomically; throws hmd::InputError naming the path when it cannot.
void write_file_atomically(const std::string& path, const std::string& content);

/// A file written piece by piece, then put in place by commit(); without commit() (an error, an
/// exception) the temporary is removed and `path` is untouched. Throws InputError naming the path.
class AtomicFile {
 public:
  explicit AtomicFile(const std::string& path);
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile();
  std::ostream& stream() { return out_; }
  void commit();

 private:
  std::string path_, temp_;
  std::ofstream out_;
  bool committed_ = false;
};

/// "-" and 64 random bits: a name part no other process uses, on this host or another sharing the
/// folder (process ids repeat across hosts and containers).
std::string unique_suffix();

/// The whole file; throws InputError naming it when it cannot be read.
std::string read_file(const std::string& path);

}  // namespace hmd::core
