// Output files are written atomically: to a temporary name beside the target, then renamed, so a
// crash or an error never leaves a half-written file under the real name. Missing directories on
// the way to an output are created.
#pragma once

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

namespace hmd::core {

/// Creates `dir` and its parents unless it is a directory already; throws InputError naming
/// `for_file` (or `dir`) when it exists as something else or cannot be made.
void create_output_directory(const std::string& dir, const std::string& for_file = {});

/// Throws InputError naming `path` when it exists and is not a regular file (a folder, a device, a
/// pipe or a socket: reading a FIFO would wait for ever). A missing path is the caller's to report.
void require_regular_file(const std::string& path);

/// Whether a file may name files outside its own folder (glTF buffer and image URIs, the images of a
/// capture set). Off unless turned on for the process (the CLI's --allow-outside-refs): a file from
/// elsewhere cannot make hmdsim read /etc/passwd or another user's files.
void allow_outside_references(bool allowed);
/// Why `referenced` (a path as resolved for reading, symbolic links followed) may not be read for
/// `referencing_file`: "\"REFERENCED\" lies outside \"FOLDER\", …" when it is not inside that file's
/// folder and outside references are not allowed; empty when it may.
std::string outside_folder_reason(const std::string& referenced, const std::string& referencing_file);

/// One spelling of `path`: absolute, `.` and `..` resolved, symbolic links followed where they exist.
/// A path the file system cannot resolve (a name over 255 bytes, a link loop) is kept lexically
/// normalised, so a file's text cannot make this throw.
std::string resolved_path(const std::string& path);

/// Writes `content` to `path` atomically (its directory created); throws hmd::InputError naming the path when it cannot.
void write_file_atomically(const std::string& path, const std::string& content);

/// A file written piece by piece, then put in place by commit(); without commit() (an error, an
/// exception) the temporary is removed and `path` is untouched. Throws InputError naming the path;
/// commit() checks every write and the close (a full disk is an error, not a short file). A path
/// that is a character device or a pipe (/dev/null, a FIFO; "-" is stdout) is written directly;
/// any other non-regular file is refused.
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

/// `path` as a file written to `recording_file` should record it: relative to that file's folder,
/// so that the folder can be moved or shared (an empty path stays empty).
std::string path_from_file(const std::string& path, const std::string& recording_file);
/// A path read from `recording_file`: relative ones are from that file's folder.
std::string resolve_from_file(const std::string& recorded, const std::string& recording_file);
/// Every string member of `doc` (at any depth) that names a file or folder by its key ("file",
/// "…_file", "image", "cloud", "output", "captures", "manifest", "headset", "nominal", "truth",
/// "calibrated", "calibrated_headset", "lut"), given relative to the working directory or absolute,
/// rewritten by path_from_file.
void record_paths_from_file(nlohmann::json& doc, const std::string& recording_file);

/// The whole file; throws InputError naming it when it cannot be read.
std::string read_file(const std::string& path);

}  // namespace hmd::core
