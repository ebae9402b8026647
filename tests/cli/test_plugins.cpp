// Plugins as graphrun meets them: loaded from --plugin (before or after the subcommand) and
// MXR_PLUGIN_PATH (files and folders), shown by `graphrun nodes`, run in a graph; and every
// way loading one fails, each an exit 2 naming the file.
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "runtime/plugin.hpp"
#include "tests/cli/graphrun_process.hpp"

namespace fs = std::filesystem;
using mxr::json;
using mxr::testing::graphrun;
using mxr::testing::Result;
using mxr::testing::scratch;
using mxr::testing::slurp;

namespace {

std::string plugin(const std::string& name) { return std::string(PLUGIN_DIR) + "/libmxr_test_" + name + ".so"; }

// source.counter 0..4 -> plugin_test.square -> sink.jsonl at `out`.
fs::path squares_graph(const fs::path& out) {
  fs::path g = scratch() / "squares.json";
  std::ofstream(g) << R"({"format": "mxr.graph", "version": 1, "nodes": [
  {"id": "n", "type": "source.counter", "params": {"count": 5}},
  {"id": "sq", "type": "plugin_test.square"},
  {"id": "out", "type": "sink.jsonl", "params": {"path": ")" << out.string() << R"("}}],
"edges": [{"from": "n.value", "to": "sq.in"}, {"from": "sq.out", "to": "out.in"}]})";
  return g;
}

std::vector<std::int64_t> squares_written(const fs::path& out) {
  std::vector<std::int64_t> values;
  std::ifstream in(out);
  for (std::string line; std::getline(in, line);) values.push_back(json::parse(line)["value"].get<std::int64_t>());
  return values;
}

const std::vector<std::int64_t> kSquares{0, 1, 4, 9, 16};

}  // namespace

TEST_CASE("plugin: its node runs in a graph, from --plugin before or after the subcommand" * doctest::timeout(60)) {
  fs::path out = scratch() / "before.jsonl";
  Result before = graphrun({"--plugin", plugin("square"), "run", squares_graph(out).string(), "--quiet"});
  INFO(before.err);
  REQUIRE(before.code == 0);
  CHECK(squares_written(out) == kSquares);

  out = scratch() / "after.jsonl";
  Result after = graphrun({"run", squares_graph(out).string(), "--plugin", plugin("square"), "--quiet"});
  INFO(after.err);
  REQUIRE(after.code == 0);
  CHECK(squares_written(out) == kSquares);

  // Its param, through its typed handle.
  out = scratch() / "plus.jsonl";
  Result plus = graphrun({"--plugin", plugin("square"), "run", squares_graph(out).string(), "--set", "sq.plus=1", "--quiet"});
  INFO(plus.err);
  REQUIRE(plus.code == 0);
  CHECK(squares_written(out) == std::vector<std::int64_t>{1, 2, 5, 10, 17});
  Result bad_plus = graphrun({"--plugin", plugin("square"), "run", squares_graph(out).string(), "--set", "sq.plus=x"});
  CHECK(bad_plus.code == 2);
  CHECK(bad_plus.err.find("/nodes/1/params/plus") != std::string::npos);

  Result without = graphrun({"validate", squares_graph(out).string()});
  CHECK(without.code == 2);
  CHECK(without.err.find("unknown node type 'plugin_test.square'") != std::string::npos);
}

TEST_CASE("plugin: MXR_PLUGIN_PATH names files and folders, colon-separated; a file named twice loads once" *
          doctest::timeout(60)) {
  fs::path folder = scratch() / "plugins";
  fs::create_directories(folder);
  fs::copy_file(plugin("square"), folder / "libsquare.so", fs::copy_options::overwrite_existing);
  std::ofstream(folder / "README") << "not a plugin: only *.so files in a folder are loaded\n";

  fs::path out = scratch() / "folder.jsonl";
  Result from_folder = graphrun({"run", squares_graph(out).string(), "--quiet"}, {"MXR_PLUGIN_PATH=::" + folder.string() + ":"});
  INFO(from_folder.err);
  REQUIRE(from_folder.code == 0);
  CHECK(squares_written(out) == kSquares);

  out = scratch() / "file.jsonl";
  Result twice = graphrun({"run", squares_graph(out).string(), "--plugin", plugin("square"), "--quiet"},
                          {"MXR_PLUGIN_PATH=" + plugin("square") + ":" + plugin("square")});
  INFO(twice.err);
  REQUIRE(twice.code == 0);
  CHECK(squares_written(out) == kSquares);

  Result missing = graphrun({"nodes"}, {"MXR_PLUGIN_PATH=" + folder.string() + ":" + (scratch() / "no_such_dir").string()});
  CHECK(missing.code == 2);
  CHECK(missing.err == "MXR_PLUGIN_PATH entry '" + (scratch() / "no_such_dir").string() + "': no such file or folder\n");
}

TEST_CASE("plugin: graphrun nodes and describe say where each type comes from" * doctest::timeout(60)) {
  Result text = graphrun({"nodes", "--plugin", plugin("square")});
  REQUIRE(text.code == 0);
  CHECK(text.out.rfind("built in:\n  ", 0) == 0);
  CHECK(text.out.find("\n  util.passthrough ") != std::string::npos);
  CHECK(text.out.find("\nplugin " + plugin("square") + ":\n  plugin_test.square       Squares an integer\n") !=
        std::string::npos);

  Result j = graphrun({"nodes", "--json"}, {"MXR_PLUGIN_PATH=" + plugin("square")});
  REQUIRE(j.code == 0);
  int from_plugin = 0, built_in = 0;
  for (const auto& t : json::parse(j.out)) {
    if (t["type"] == "plugin_test.square") {
      CHECK(t["origin"] == "plugin " + plugin("square"));
      ++from_plugin;
    } else {
      CHECK(t["origin"] == "built in");
      ++built_in;
    }
  }
  CHECK(from_plugin == 1);
  CHECK(built_in >= 30);

  Result d = graphrun({"describe", "plugin_test.square", "--plugin", plugin("square")});
  REQUIRE(d.code == 0);
  CHECK(d.out.rfind("plugin_test.square: Squares an integer\nfrom plugin " + plugin("square") + "\n", 0) == 0);
}

TEST_CASE("plugin: two plugins registering one type is an error naming both files" * doctest::timeout(60)) {
  Result r = graphrun({"nodes", "--plugin", plugin("square"), "--plugin", plugin("square_twin")});
  CHECK(r.code == 2);
  CHECK(r.out.empty());
  CHECK(r.err == plugin("square_twin") + ": node type 'plugin_test.square': registered twice: by plugin " +
                     plugin("square") + " and by plugin " + plugin("square_twin") + "\n");

  Result builtin = graphrun({"nodes", "--plugin", plugin("builtin_clash")});
  CHECK(builtin.code == 2);
  CHECK(builtin.err == plugin("builtin_clash") + ": node type 'util.passthrough': registered twice: by built in and by plugin " +
                           plugin("builtin_clash") + "\n");
}

TEST_CASE("plugin: built against another ABI version is an error naming both versions and the file" *
          doctest::timeout(60)) {
  Result r = graphrun({"nodes", "--plugin", plugin("old_abi")});
  CHECK(r.code == 2);
  CHECK(r.err == plugin("old_abi") + ": built against mxr ABI version " + std::to_string(MXR_ABI_VERSION - 1) +
                     ", but this mxr has ABI version " + std::to_string(MXR_ABI_VERSION) +
                     ": rebuild the plugin against this mxr\n");
}

TEST_CASE("plugin: one that cannot be loaded is an error naming the file and dlerror's reason" * doctest::timeout(60)) {
  fs::path text = scratch() / "libtext.so";
  std::ofstream(text) << std::string(200, 'x') << "\n";  // longer than an ELF header
  Result not_elf = graphrun({"nodes", "--plugin", text.string()});
  CHECK(not_elf.code == 2);
  CHECK(not_elf.err.rfind(text.string() + ": cannot load plugin: ", 0) == 0);
  CHECK(not_elf.err.find("invalid ELF header") != std::string::npos);

  Result unresolved = graphrun({"nodes", "--plugin", plugin("unresolved")});
  CHECK(unresolved.code == 2);
  CHECK(unresolved.err.rfind(plugin("unresolved") + ": cannot load plugin: ", 0) == 0);
  CHECK(unresolved.err.find("undefined symbol: mxr_test_no_such_function") != std::string::npos);

  Result none = graphrun({"nodes", "--plugin", "no/such/plugin.so"});
  CHECK(none.code == 2);
  CHECK(none.err == "no/such/plugin.so: no such plugin file\n");
}

TEST_CASE("plugin: no registration function, or one that throws, is an error naming the file" * doctest::timeout(60)) {
  Result no_entry = graphrun({"nodes", "--plugin", plugin("no_entry")});
  CHECK(no_entry.code == 2);
  CHECK(no_entry.err == plugin("no_entry") +
                            ": not an mxr plugin: it does not export mxr_plugin_abi_version (define its registration "
                            "with MXR_PLUGIN from runtime/plugin.hpp)\n");

  Result bad = graphrun({"nodes", "--plugin", plugin("bad_spec")});
  CHECK(bad.code == 2);
  CHECK(bad.err == plugin("bad_spec") + ": node type 'plugin_test.bad': input 'in' has unknown port type 'no.such'\n");
}

TEST_CASE("plugin: every plugin that fails is reported, one line each" * doctest::timeout(60)) {
  Result r = graphrun({"nodes", "--plugin", plugin("old_abi"), "--plugin", plugin("square"), "--plugin", plugin("no_entry")},
                      {"MXR_PLUGIN_PATH=" + plugin("bad_spec")});
  CHECK(r.code == 2);
  std::istringstream lines(r.err);
  std::vector<std::string> first_words;
  for (std::string line; std::getline(lines, line);) first_words.push_back(line.substr(0, line.find(": ")));
  CHECK(first_words == std::vector<std::string>{plugin("bad_spec"), plugin("old_abi"), plugin("no_entry")});
}
