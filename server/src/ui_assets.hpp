#pragma once
// The dashboard's files (server/ui/ and Chart.js), compiled into the binary at build time by
// server/ui/embed_assets.cmake: the service serves them with no files, network or CDN at run time.

#include <span>
#include <string_view>

namespace ehatune::server::detail {

struct UiAsset {
  std::string_view path;          ///< URL path: "/" for the page, "/ui/app.js", ...
  std::string_view content_type;  ///< e.g. "text/javascript; charset=utf-8"
  std::string_view etag;          ///< strong ETag, quoted: the first 16 hex digits of its SHA-256
  std::string_view bytes;         ///< the file's content
};

/// Every embedded asset (generated: ui_assets.cpp in the build tree).
[[nodiscard]] std::span<const UiAsset> ui_assets();

}  // namespace ehatune::server::detail
