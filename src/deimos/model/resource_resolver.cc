#include "deimos/model/resource_resolver.h"

#include <tinyxml2.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <deque>
#include <system_error>

namespace deimos::model {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxCrawlDepth = 5;

void AppendColonList(const char* value, std::vector<fs::path>& out) {
  if (!value) return;
  std::string_view s(value);
  while (!s.empty()) {
    const size_t colon = s.find(':');
    std::string_view part = s.substr(0, colon);
    if (!part.empty()) out.emplace_back(std::string(part));
    if (colon == std::string_view::npos) break;
    s.remove_prefix(colon + 1);
  }
}

std::optional<std::string> PackageXmlName(const fs::path& dir) {
  std::error_code ec;
  const fs::path xml = dir / "package.xml";
  if (!fs::is_regular_file(xml, ec)) return std::nullopt;
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(xml.c_str()) != tinyxml2::XML_SUCCESS) return std::nullopt;
  const tinyxml2::XMLElement* root = doc.RootElement();
  const tinyxml2::XMLElement* name = root ? root->FirstChildElement("name") : nullptr;
  if (!name || !name->GetText()) return std::nullopt;
  std::string text = name->GetText();
  text.erase(0, text.find_first_not_of(" \t\r\n"));
  text.erase(text.find_last_not_of(" \t\r\n") + 1);
  return text;
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

std::vector<fs::path> PackageSearchPath(std::span<const fs::path> extra) {
  std::vector<fs::path> out(extra.begin(), extra.end());
  AppendColonList(std::getenv("DEIMOS_PACKAGE_PATH"), out);
  AppendColonList(std::getenv("ROS_PACKAGE_PATH"), out);
  return out;
}

std::optional<fs::path> FindWithExtensionCase(const fs::path& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return path;
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  if (!fs::is_directory(dir, ec)) return std::nullopt;
  const std::string stem = path.stem().string();
  const std::string ext = Lower(path.extension().string());
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    const fs::path name = e.path().filename();
    if (name.stem().string() == stem && Lower(name.extension().string()) == ext) return e.path();
  }
  return std::nullopt;
}

ResourceResolver::ResourceResolver(std::vector<fs::path> search_path) : search_path_(std::move(search_path)) {}

void ResourceResolver::IndexOnce() const {
  std::call_once(indexed_, [this] {
    for (const fs::path& root : search_path_) {
      std::deque<std::pair<fs::path, int>> queue{{root, 0}};
      while (!queue.empty()) {
        auto [dir, depth] = queue.front();
        queue.pop_front();
        if (auto name = PackageXmlName(dir)) {
          packages_.emplace(*name, dir);  // first one on the path wins
          if (depth > 0) continue;          // do not descend into packages (rospack)
        }
        if (depth >= kMaxCrawlDepth) continue;
        std::error_code ec;
        for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
          const std::string fname = e.path().filename().string();
          if (fname.empty() || fname[0] == '.') continue;
          if (e.is_directory(ec) && !e.is_symlink(ec)) queue.emplace_back(e.path(), depth + 1);
        }
      }
    }
  });
}

std::optional<fs::path> ResourceResolver::FindPackage(const std::string& name) const {
  std::error_code ec;
  for (const fs::path& dir : search_path_) {
    if (dir.filename() == name && fs::is_directory(dir, ec)) return dir;
    if (fs::is_directory(dir / name, ec)) return dir / name;
  }
  IndexOnce();
  auto it = packages_.find(name);
  if (it != packages_.end()) return it->second;
  return std::nullopt;
}

std::string NormalizeUri(std::string_view uri, std::string* odd) {
  std::vector<std::string> what;
  const size_t first = uri.find_first_not_of(" \t\r\n");
  const size_t last = uri.find_last_not_of(" \t\r\n");
  std::string u = first == std::string_view::npos ? std::string() : std::string(uri.substr(first, last - first + 1));
  if (u.size() != uri.size()) what.push_back("white space around it");
  const size_t colon = u.find(':');
  if (colon != std::string::npos && colon > 1) {  // a scheme (not a Windows drive letter)
    std::string scheme = u.substr(0, colon);
    std::string lower = scheme;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if ((lower == "package" || lower == "file") && scheme != lower) {
      what.push_back("an upper-case scheme");
      u = lower + u.substr(colon);
    }
    if (lower == "package") {
      size_t slashes = 0;
      while (colon + 1 + slashes < u.size() && (u[colon + 1 + slashes] == '/' || u[colon + 1 + slashes] == '\\')) ++slashes;
      if (slashes != 2) {
        what.push_back(slashes > 2 ? "an empty authority (package:///NAME)" : "a missing slash (package:/NAME)");
        u = "package://" + u.substr(colon + 1 + slashes);
      }
    }
  }
  if (u.find('\\') != std::string::npos) {
    what.push_back("backslashes as separators");
    std::replace(u.begin(), u.end(), '\\', '/');
  }
  if (odd) {
    odd->clear();
    for (size_t i = 0; i < what.size(); ++i) *odd += (i ? ", " : "") + what[i];
  }
  return u;
}

Result<fs::path> ResourceResolver::Resolve(std::string_view raw_uri, const fs::path& base_dir) const {
  const std::string normalized = NormalizeUri(raw_uri);
  const std::string_view uri = normalized;
  fs::path candidate;
  if (uri.starts_with("package://")) {
    std::string_view rest = uri.substr(10);
    const size_t slash = rest.find('/');
    const std::string name(rest.substr(0, slash));
    if (name.empty()) return NotFound("malformed package URI '" + std::string(uri) + "'");
    auto package = FindPackage(name);
    if (!package) {
      std::string searched;
      for (const fs::path& p : search_path_) searched += (searched.empty() ? "" : ":") + p.string();
      return NotFound("package '" + name + "' is not on the package path (" +
                      (searched.empty() ? std::string("empty; use --package-path or DEIMOS_PACKAGE_PATH")
                                        : "searched " + searched) +
                      ")");
    }
    candidate = slash == std::string_view::npos ? *package : *package / std::string(rest.substr(slash + 1));
  } else if (uri.starts_with("file://")) {
    candidate = fs::path(std::string(uri.substr(7)));
    if (candidate.is_relative()) candidate = base_dir / candidate;
  } else if (uri.find("://") != std::string_view::npos) {
    return NotFound("unsupported URI scheme in '" + std::string(uri) + "' (use package://, file:// or a path)");
  } else {
    candidate = fs::path(std::string(uri));
    if (candidate.is_relative()) candidate = base_dir / candidate;
  }
  if (auto found = FindWithExtensionCase(candidate)) return fs::path(found->lexically_normal());
  return NotFound("no file " + candidate.lexically_normal().string());
}

}  // namespace deimos::model
