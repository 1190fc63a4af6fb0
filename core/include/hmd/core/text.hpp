// Text for messages: "did you mean" suggestions and one-line error text.
#pragma once

#include <string>
#include <vector>

namespace hmd {

/// The candidate nearest to `word` by edit distance when it is near enough to be a typo of it (at
/// most max(2, length / 3) edits); empty otherwise. For "did you mean" in messages.
std::string nearest_name(const std::string& word, const std::vector<std::string>& candidates);
/// `text` as one line: each line break, with the blanks round it, becomes "; " (library messages
/// that span lines, such as libpng's, reach the user as one line).
std::string one_line(const std::string& text);
/// True when `text` is valid UTF-8 without control characters (U+0000–U+001F, U+007F–U+009F): text
/// that can be printed to a terminal without it being able to move the cursor, recolour or retitle
/// it. Every string a file gives hmdsim must be (names, units, descriptions, paths).
bool is_printable_text(const std::string& text);

}  // namespace hmd
