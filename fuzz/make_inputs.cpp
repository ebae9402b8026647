// Writes what scripts/fuzz.sh gives the harnesses besides the inputs read in place:
//   fuzz_inputs OUT GRAPH...
//   OUT/graph.dict  a libFuzzer dictionary: the graph format's keys and words, and every
//                   node type, port name, port type, param name and enum value of the
//                   built-in registry's specs (what `graphrun nodes --json` lists)
//   OUT/set/        one --set line per param of every node of the GRAPHs (its value there,
//                   else its default)
//   OUT/params/     every param value the GRAPHs give, one JSON value a file
//   OUT/rig/, pfm/, png/, obj/  small valid files of each kind, written by mxr's own
//                   writers (what the tests write to temporary files)
#include <filesystem>
#include <limits>
#include <opencv2/core.hpp>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>

#include "nodes/io/image_files.hpp"
#include "nodes/io/synthetic_stereo.hpp"
#include "nodes/register_all.hpp"
#include "nodes/stereo/rig_io.hpp"
#include "runtime/json_pos.hpp"

namespace {

// One dictionary entry: a quoted string with \ and " escaped, other bytes as \xNN.
std::string entry(const std::string& token) {
  static const char* hex = "0123456789abcdef";
  std::string out = "\"";
  for (const unsigned char c : token) {
    if (c == '\\' || c == '"') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20 || c >= 0x7f) {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

void write_file(const std::filesystem::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + p.string());
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  if (argc < 2) {
    std::cerr << "usage: fuzz_inputs OUT GRAPH...\n";
    return 2;
  }
  const fs::path out = argv[1];
  fs::create_directories(out / "set");
  fs::create_directories(out / "params");
  const mxr::Registry& registry = mxr::builtin_registry();

  // Words as they appear in graph files: JSON strings (quoted) and the bare names.
  std::set<std::string> words = {"mxr.graph", "$schema", "format", "version", "name", "doc", "partitions",
                                 "threads", "main_thread", "nodes", "id", "type", "partition", "params",
                                 "on_error", "stop", "skip", "edges", "from", "to", "queue", "capacity",
                                 "policy", "block", "drop_oldest", "latest", "ui", "pos", "groups", "comments"};
  for (const mxr::NodeType* t : registry.all()) {
    words.insert(t->spec.type);
    for (const auto* ports : {&t->spec.inputs, &t->spec.outputs})
      for (const mxr::PortSpec& p : *ports) {
        words.insert(p.name);
        if (!p.type.empty()) words.insert(p.type);
      }
    for (const mxr::ParamSpec& p : t->spec.params) {
      words.insert(p.name);
      for (const std::string& c : p.choices) words.insert(c);
    }
  }
  std::ostringstream dict;
  for (const std::string& w : words) dict << entry(w) << '\n' << entry("\"" + w + "\"") << '\n';
  for (const char* s : {"{", "}", "[", "]", ":", ",", "true", "false", "null", "-1", "1e308", "\": "})
    dict << entry(s) << '\n';
  write_file(out / "graph.dict", dict.str());

  int sets = 0, values = 0;
  for (int a = 2; a < argc; ++a) {
    std::ifstream in(argv[a]);
    std::ostringstream text;
    text << in.rdbuf();
    mxr::JsonSyntaxError error;
    const std::optional<mxr::json> doc = mxr::parse_json(text.str(), error);
    if (!doc || !doc->is_object() || !doc->contains("nodes")) {
      std::cerr << "fuzz_inputs: " << argv[a] << ": not a graph file\n";
      return 1;
    }
    for (const mxr::json& n : (*doc)["nodes"]) {
      const mxr::NodeType* t = registry.find(n.value("type", ""));
      if (!t) continue;
      const mxr::json given = n.value("params", mxr::json::object());
      for (const mxr::ParamSpec& p : t->spec.params) {
        const bool has = given.contains(p.name);
        if (!has && p.required()) continue;
        const mxr::json& v = has ? given[p.name] : p.default_value;
        write_file(out / "set" / std::to_string(sets++), n.value("id", "") + "." + p.name + "=" + v.dump());
        if (has) write_file(out / "params" / std::to_string(values++), v.dump());
      }
    }
  }
  // A small rig (its maps are built by the harness) in each FileStorage format.
  mxr::SyntheticScene scene;
  scene.size = {64, 48};
  fs::create_directories(out / "rig");
  for (const char* ext : {".yml", ".xml", ".json"})
    mxr::stereo::save_rig((out / "rig" / (std::string("rig") + ext)).string(), mxr::synthetic_rig(scene));
  // Disparity maps: float PFM (one and three channels), 16-bit PNG with unknown pixels.
  fs::create_directories(out / "pfm");
  fs::create_directories(out / "png");
  cv::Mat d(6, 8, CV_32F);
  cv::randu(d, 0, 64);
  d.at<float>(2, 3) = std::numeric_limits<float>::infinity();
  mxr::write_pfm((out / "pfm" / "gray.pfm").string(), d);
  cv::Mat c;
  cv::merge(std::vector<cv::Mat>{d, d, d}, c);
  mxr::write_pfm((out / "pfm" / "colour.pfm").string(), c);
  d.at<float>(2, 3) = std::numeric_limits<float>::quiet_NaN();
  mxr::write_image((out / "png" / "disparity16.png").string(), d, 4.0);
  cv::Mat g;
  d.convertTo(g, CV_8U);
  mxr::write_image((out / "png" / "disparity8.png").string(), g);
  // OBJ: a quad and a triangle without normals, a cube with normals, negative indices.
  fs::create_directories(out / "obj");
  write_file(out / "obj" / "quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\nf 1 2 5\n");
  write_file(out / "obj" / "normals.obj",
             "o cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 -1\nvt 0 0\nvt 1 1\n"
             "g front\nusemtl red\nf 1/1/1 2/2/1 3/2/1 4/1/1\ns 1\nf -4//1 -3//1 -2//1\n");

  std::cout << "fuzz_inputs: " << words.size() << " words, " << sets << " --set lines, " << values
            << " param values in " << out.string() << '\n';
  return 0;
}
