// A self-contained HTML page for reports (hmdsim pipeline's report.html): headings, text, tables
// and PNG images inlined as data: URIs, so the one file shows everything without its folder.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace hmd::core {

/// RFC 4648 base64 of `bytes` (with '=' padding).
std::string base64(const std::string& bytes);
/// `text` with &, <, >, " and ' escaped for HTML.
std::string html_escape(const std::string& text);

class HtmlPage {
 public:
  explicit HtmlPage(std::string title);
  void heading(const std::string& text, int level = 2);
  void paragraph(const std::string& text);
  /// A table of text cells (escaped); numeric cells are best formatted by the caller.
  void table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows);
  /// PNG files side by side, each with its caption, shown at most `width_px` wide. Throws
  /// InputError naming a file that cannot be read or is not a PNG.
  void images(const std::vector<std::pair<std::string, std::string>>& png_and_caption, int width_px = 320);
  /// The whole document.
  std::string html() const;

 private:
  std::string title_, body_;
};

}  // namespace hmd::core
