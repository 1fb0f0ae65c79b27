#pragma once
// The dashboard (GET /ui, /ui/sessions/{id}, /ui/assets/{name}): its files, built into the
// binary from server/ui/ (ui_assets.cmake), and the answers that serve them. The page is
// static and holds nothing of a tenant's, so it is served without a token; the page asks for
// one and sends it with every API request it makes.

#include <cstddef>
#include <span>
#include <string_view>

#include "http/http_message.hpp"

namespace sindyrl {

struct UiAsset {
  std::string_view name;  // the file's base name: "app.mjs"
  std::string_view content_type;
  std::string_view body;
};

// Every embedded file, in the order of ui_assets.cmake.
std::span<const UiAsset> UiAssets();
// Null when there is no file of that name.
const UiAsset* FindUiAsset(std::string_view name);

// Only this origin's scripts, styles, images and connections; nothing inline, no eval, no
// frames, no plugins, no <base>, no form posts: a page that showed a session's names (which a
// client chose) cannot be made to run or load anything else.
inline constexpr std::string_view kUiContentSecurityPolicy =
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self'; "
    "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

// Whether `path` (as sent, not decoded) is the page's: "/ui" or below "/ui/". These pass the
// request gate without a token.
bool IsUiPath(std::string_view path);

// The page (index.html) for /ui and /ui/sessions/{id}: the script reads the path.
HttpResponse UiPage();
// /ui/assets/{name}: the file, or 404 not_found.
HttpResponse UiAssetResponse(std::string_view name);

}  // namespace sindyrl
