# cmake -DIN=page.html -DOUT=page.cpp -P embed_page.cmake: the page `cdpr view` serves, made a
# C++ string constant, so the program carries it (no file to install, nothing fetched).
file(READ ${IN} content)
file(WRITE ${OUT} "// Generated from apps/cdpr/view_page.html by apps/cdpr/embed_page.cmake: do not edit.
namespace cdpr::cli {
extern const char* const kViewPageHtml;
const char* const kViewPageHtml = R\"cdprpage(${content})cdprpage\";
}  // namespace cdpr::cli
")
