// A self-contained HTML page for reports (hmdsim pipeline's report.html): headings, text, tables,
// inline SVG figures and PNG images inlined as data: URIs, so the one file shows everything without
// its folder. A click on an image shows it at full size; a script checks on load that every image
// decoded and no script failed, and records the outcome as the body's data-self-check ("ok" or what
// failed), which a headless browser can read.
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
  /// A table of text cells (escaped); numeric cells are best formatted by the caller. A cell that
  /// reads exactly "pass" is shown green, "FAIL" red.
  void table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows);
  /// PNG files side by side, each with its caption, shown at most `width_px` wide. Throws
  /// InputError naming a file that cannot be read or is not a PNG.
  void images(const std::vector<std::pair<std::string, std::string>>& png_and_caption, int width_px = 320);
  /// An SVG drawing (markup made by the caller's code, inserted as it is) with its caption.
  void figure(const std::string& svg, const std::string& caption);
  /// The whole document.
  std::string html() const;

 private:
  std::string title_, body_;
};

}  // namespace hmd::core
