#include "runtime/plugin.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <sstream>

namespace mxr {

namespace fs = std::filesystem;

namespace {

// Restores the registry's origin when a plugin's registration ends, thrown or not.
class OriginScope {
 public:
  OriginScope(Registry& registry, const std::string& origin) : registry_(registry), saved_(registry.origin()) {
    registry_.set_origin(origin);
  }
  ~OriginScope() { registry_.set_origin(saved_); }
  OriginScope(const OriginScope&) = delete;
  OriginScope& operator=(const OriginScope&) = delete;

 private:
  Registry& registry_;
  std::string saved_;
};

}  // namespace

int abi_version() { return MXR_ABI_VERSION; }

void load_plugin(Registry& registry, const std::string& file) {
  auto fail = [&](const std::string& what) { throw Error(file + ": " + what); };
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) fail("no such plugin file");
  // An absolute path, so that dlopen does not search the library path for "libx.so".
  // RTLD_NOW: a symbol the plugin needs and this mxr lacks is an error here, not a crash
  // at its first call.
  void* handle = dlopen(fs::absolute(file).c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) fail(std::string("cannot load plugin: ") + dlerror());
  using AbiFn = int (*)();
  using RegisterFn = void (*)(Registry&);
  auto abi = reinterpret_cast<AbiFn>(dlsym(handle, "mxr_plugin_abi_version"));
  auto add = reinterpret_cast<RegisterFn>(dlsym(handle, "mxr_plugin_register"));
  if (abi == nullptr || add == nullptr)
    fail(std::string("not an mxr plugin: it does not export ") +
         (abi == nullptr ? "mxr_plugin_abi_version" : "mxr_plugin_register") +
         " (define its registration with MXR_PLUGIN from runtime/plugin.hpp)");
  if (int built = abi(); built != abi_version())
    fail("built against mxr ABI version " + std::to_string(built) + ", but this mxr has ABI version " +
         std::to_string(abi_version()) + ": rebuild the plugin against this mxr");
  OriginScope scope(registry, file);
  try {
    add(registry);
  } catch (const std::exception& e) {
    fail(e.what());
  }
}

std::vector<std::string> plugin_search_path(const std::string& path) {
  std::vector<std::string> files;
  std::stringstream entries(path);
  for (std::string entry; std::getline(entries, entry, ':');) {
    if (entry.empty()) continue;
    std::error_code ec;
    if (fs::is_directory(entry, ec)) {
      std::vector<std::string> in_folder;
      for (const auto& f : fs::directory_iterator(entry, ec))
        if (f.path().extension() == ".so" && f.is_regular_file(ec)) in_folder.push_back(f.path().string());
      std::sort(in_folder.begin(), in_folder.end());
      files.insert(files.end(), in_folder.begin(), in_folder.end());
    } else if (fs::exists(entry, ec)) {
      files.push_back(entry);
    } else {
      throw Error("MXR_PLUGIN_PATH entry '" + entry + "': no such file or folder");
    }
  }
  return files;
}

void load_plugins(Registry& registry, const std::vector<std::string>& files) {
  std::set<fs::path> loaded;
  std::string errors;
  for (const std::string& file : files) {
    std::error_code ec;
    fs::path real = fs::canonical(file, ec);
    if (!ec && !loaded.insert(real).second) continue;
    try {
      load_plugin(registry, file);
    } catch (const Error& e) {
      errors += (errors.empty() ? "" : "\n") + std::string(e.what());
    }
  }
  if (!errors.empty()) throw Error(errors);
}

}  // namespace mxr
