#include "ui/ui_assets.hpp"

#include <string>

namespace sindyrl {

// ui_assets_data.cpp, generated at build time.
extern const UiAsset kUiAssetTable[];
extern const size_t kUiAssetCount;

namespace {

HttpResponse Serve(const UiAsset& asset) {
  HttpResponse r;
  r.content_type = std::string(asset.content_type);
  r.body = std::string(asset.body);
  r.headers = {
      {"Content-Security-Policy", std::string(kUiContentSecurityPolicy)},
      {"X-Content-Type-Options", "nosniff"},
      {"Referrer-Policy", "no-referrer"},
      {"X-Frame-Options", "DENY"},
      // A few tens of KB on a page load; no validators to get wrong across daemon upgrades.
      {"Cache-Control", "no-store"},
  };
  return r;
}

}  // namespace

std::span<const UiAsset> UiAssets() { return {kUiAssetTable, kUiAssetCount}; }

const UiAsset* FindUiAsset(std::string_view name) {
  for (const UiAsset& a : UiAssets()) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

bool IsUiPath(std::string_view path) { return path == "/ui" || path.rfind("/ui/", 0) == 0; }

HttpResponse UiPage() {
  const UiAsset* page = FindUiAsset("index.html");
  if (!page) return ErrorResponse(500, "internal", "the daemon was built without its page");
  return Serve(*page);
}

HttpResponse UiAssetResponse(std::string_view name) {
  const UiAsset* asset = name == "index.html" ? nullptr : FindUiAsset(name);
  if (!asset) {
    return ErrorResponse(404, "not_found", "no file '" + Shown(name) + "' in the page's assets");
  }
  return Serve(*asset);
}

}  // namespace sindyrl
