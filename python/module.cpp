// mxr._mxr: the C++ half of the Python module (python/mxr/__init__.py is the other half),
// over mxr::Pipeline (runtime/pipeline.hpp).
//
//   g = mxr.Graph.load("graphs/hand_ar.json", set={"cam.count": 300})
//   spheres = g.tap("sphere.spheres")     # before the run
//   g.start()                             # or g.run(): blocks, Ctrl-C stops it
//   for packet in spheres: print(packet.seq, packet.value)
//   g.wait()
//
// A graph that does not load raises mxr.GraphError, whose `problems` are the loader's
// (file, line, col, pointer, node, message) and whose str() is every located line, as
// `graphrun validate` prints them; a run that fails raises mxr.Error naming node and seq.
//
// The GIL: every call that may wait (run, wait, stop, a tap's next packet, a push into a
// full inbox) releases it and waits in slices of kSignalPoll, taking it back between
// slices only to check for signals, so Ctrl-C reaches Python as KeyboardInterrupt.
// Images leave as numpy arrays over the packet's own pixels: the array's base owns a copy
// of the Packet (a shared handle), so the pixels live as long as the array, and the array
// is read-only because packets are immutable.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cstring>
#include <opencv2/core.hpp>

#include "nodes/opencv_parallel.hpp"
#include "nodes/register_all.hpp"
#include "nodes/types.hpp"
#include "runtime/graph.hpp"
#include "runtime/pipeline.hpp"

namespace py = pybind11;

namespace mxr {
namespace {

py::object to_python(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return py::none();
    case json::value_t::boolean: return py::bool_(j.get<bool>());
    case json::value_t::number_integer: return py::int_(j.get<std::int64_t>());
    case json::value_t::number_unsigned: return py::int_(j.get<std::uint64_t>());
    case json::value_t::number_float: return py::float_(j.get<double>());
    case json::value_t::string: return py::str(j.get_ref<const std::string&>());
    case json::value_t::array: {
      py::list list;
      for (const auto& item : j) list.append(to_python(item));
      return list;
    }
    case json::value_t::object: {
      py::dict dict;
      for (const auto& [key, value] : j.items()) dict[py::str(key)] = to_python(value);
      return dict;
    }
    default: return py::none();  // binary and discarded values never come from the loader
  }
}

// Python values as JSON: what a graph document, a --set value or a pushed or emitted
// struct value (spheres, markers) may hold. numpy arrays and scalars count as the lists
// and numbers they are.
json from_python(py::handle h, const std::string& where) {
  if (h.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) return h.cast<std::int64_t>();
  if (py::isinstance<py::float_>(h)) return h.cast<double>();
  if (py::isinstance<py::str>(h)) return h.cast<std::string>();
  if (py::isinstance<py::dict>(h)) {
    json j = json::object();
    for (auto [key, value] : h.cast<py::dict>()) {
      if (!py::isinstance<py::str>(key))
        throw py::type_error(where + ": a key that is not a string (" + py::repr(key).cast<std::string>() + ")");
      std::string k = key.cast<std::string>();
      j[k] = from_python(value, where + "/" + k);
    }
    return j;
  }
  if (py::isinstance<py::list>(h) || py::isinstance<py::tuple>(h)) {
    json j = json::array();
    int i = 0;
    for (auto item : h) j.push_back(from_python(item, where + "/" + std::to_string(i++)));
    return j;
  }
  if (py::hasattr(h, "tolist")) return from_python(h.attr("tolist")(), where);  // a numpy array or scalar
  if (py::hasattr(h, "__index__")) return py::reinterpret_borrow<py::object>(h).attr("__index__")().cast<std::int64_t>();
  if (py::hasattr(h, "__float__")) return py::reinterpret_borrow<py::object>(h).attr("__float__")().cast<double>();
  throw py::type_error(where + ": " + py::repr(h).cast<std::string>() + " is not a JSON value");
}

// set={"cam.fps": 30} as the loader's "cam.fps=30": each value as JSON text, so that the
// string "30" stays a string.
std::vector<std::string> overrides_from(const std::optional<py::dict>& set) {
  std::vector<std::string> out;
  if (!set) return out;
  for (auto [key, value] : *set) {
    std::string k = py::str(key).cast<std::string>();
    out.push_back(k + "=" + from_python(value, "set[" + k + "]").dump());
  }
  return out;
}

// The registry Python loads graphs against: the built-in node types and those registered
// from Python (mxr.register).
Registry& registry() {
  static Registry r = [] {
    Registry built_in;
    register_all(built_in);
    return built_in;
  }();
  return r;
}

// One located problem as Python sees it.
struct Problem {
  std::string file;
  int line = 0, col = 0;  // 0 when not in the file (a --set, a file that cannot be read)
  std::string pointer, node, message;
  std::string text;  // the whole located line, as graphrun prints it
};

std::vector<Problem> problems_of(const GraphError& e, const std::string& file) {
  std::vector<Problem> out;
  const auto& messages = e.messages();
  const auto& located = e.problems();
  for (std::size_t i = 0; i < messages.size(); ++i) {
    Problem p{file, 0, 0, "", "", messages[i], messages[i]};
    if (i < located.size()) {
      p.line = located[i].line;
      p.col = located[i].col;
      p.pointer = located[i].pointer;
      p.node = located[i].node;
      p.message = located[i].message;
    }
    out.push_back(std::move(p));
  }
  return out;
}

// A handle that is never released: the class lives as long as the interpreter.
py::handle g_graph_error;

[[noreturn]] void raise_graph_error(const GraphError& e, const std::string& file) {
  py::object error = g_graph_error(py::str(e.what()));
  error.attr("problems") = py::cast(problems_of(e, file));
  PyErr_SetObject(g_graph_error.ptr(), error.ptr());
  throw py::error_already_set();
}

std::optional<QueuePolicy> queue_policy(const std::string& name) {
  for (QueuePolicy p : {QueuePolicy::Block, QueuePolicy::DropOldest, QueuePolicy::Latest})
    if (name == to_string(p)) return p;
  return std::nullopt;
}

constexpr std::chrono::milliseconds kSignalPoll{100};

// Raises what a pending signal handler raised (KeyboardInterrupt); the GIL is held.
void check_signals() {
  if (PyErr_CheckSignals() != 0) throw py::error_already_set();
}

py::dtype dtype_of(int depth) {
  switch (depth) {
    case CV_8U: return py::dtype::of<std::uint8_t>();
    case CV_8S: return py::dtype::of<std::int8_t>();
    case CV_16U: return py::dtype::of<std::uint16_t>();
    case CV_16S: return py::dtype::of<std::int16_t>();
    case CV_32S: return py::dtype::of<std::int32_t>();
    case CV_32F: return py::dtype::of<float>();
    case CV_64F: return py::dtype::of<double>();
    default: throw Error("an image of depth " + std::to_string(depth) + " has no numpy dtype");
  }
}

int depth_of(const py::dtype& d) {
  if (d.is(py::dtype::of<std::uint8_t>())) return CV_8U;
  if (d.is(py::dtype::of<float>())) return CV_32F;
  switch (d.kind()) {
    case 'u': return d.itemsize() == 1 ? CV_8U : d.itemsize() == 2 ? CV_16U : -1;
    case 'i': return d.itemsize() == 1 ? CV_8S : d.itemsize() == 2 ? CV_16S : d.itemsize() == 4 ? CV_32S : -1;
    case 'f': return d.itemsize() == 4 ? CV_32F : d.itemsize() == 8 ? CV_64F : -1;
    default: return -1;
  }
}

constexpr const char* kPacketCapsule = "mxr.Packet";

struct ArrayLayout {
  std::vector<py::ssize_t> shape, strides;
};
// An image as numpy sees it: rows x cols, x channels when more than one.
ArrayLayout layout_of(const cv::Mat& m) {
  ArrayLayout l{{m.rows, m.cols}, {static_cast<py::ssize_t>(m.step[0]), static_cast<py::ssize_t>(m.elemSize())}};
  if (m.channels() > 1) {
    l.shape.push_back(m.channels());
    l.strides.push_back(static_cast<py::ssize_t>(m.elemSize1()));
  }
  return l;
}

// The packet's image as a read-only array over its pixels. The capsule owns a Packet
// handle, so the pixels outlive the graph's use.
py::array image_array(const Packet& packet) {
  const cv::Mat& m = packet.get<cv::Mat>();
  ArrayLayout l = layout_of(m);
  py::capsule owner(new Packet(packet), kPacketCapsule,
                    [](PyObject* o) { delete static_cast<Packet*>(PyCapsule_GetPointer(o, kPacketCapsule)); });
  py::array a(dtype_of(m.depth()), l.shape, l.strides, m.data, owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

// One packet out of a tap: the value as Python sees it, with its seq and capture time.
struct PyPacket {
  std::int64_t seq = 0;
  Nanos capture = 0;
  std::string type;  // the port type ("disparity", "spheres3d")
  py::object value;
  std::uintptr_t data_address = 0;  // an image's first pixel, 0 for other values

  static PyPacket of(const Packet& p, const PortType* port) {
    PyPacket out{p.seq(), p.capture(), port ? port->name : "", py::none(), 0};
    if (p.holds<cv::Mat>()) {
      out.value = image_array(p);
      out.data_address = reinterpret_cast<std::uintptr_t>(p.get<cv::Mat>().data);
    } else if (port && port->cpp_type == std::type_index(p.type())) {
      out.value = to_python(port->to_json(p));
    } else {
      throw Error(std::string("a tapped packet holds ") + p.type().name() + ", which port type '" +
                  out.type + "' does not carry");
    }
    return out;
  }
};

// A tap made before the run and attached to the pipeline when the run starts (a run's
// frame cap is known only then).
struct PyTap {
  std::string output;  // "node.port"
  QueueSpec queue;
  const PortType* port = nullptr;
  std::shared_ptr<Tap> tap;  // from start on

  Tap& attached() {
    if (!tap) throw Error("tap '" + output + "': the graph has not started (call start() or run() first)");
    return *tap;
  }

  PyPacket next() {
    Tap& t = attached();
    Packet p;
    for (;;) {
      Tap::Status status;
      {
        py::gil_scoped_release unlocked;
        status = t.next(p, kSignalPoll);
      }
      if (status == Tap::Status::Ok) return PyPacket::of(p, port);
      if (status == Tap::Status::Ended) throw py::stop_iteration();
      check_signals();
    }
  }
};

// The packet whose whole image `a` is, unchanged (an input or a tapped packet given back);
// nullptr for any other array, a slice or a copy of one among them.
const Packet* packet_of(const py::array& a) {
  py::handle base = py::detail::array_proxy(a.ptr())->base;
  if (!base || !PyCapsule_IsValid(base.ptr(), kPacketCapsule)) return nullptr;
  const auto* p = static_cast<const Packet*>(PyCapsule_GetPointer(base.ptr(), kPacketCapsule));
  const cv::Mat& m = p->get<cv::Mat>();
  ArrayLayout l = layout_of(m);
  if (a.data() != m.data || a.ndim() != static_cast<py::ssize_t>(l.shape.size()) || depth_of(a.dtype()) != m.depth())
    return nullptr;
  for (std::size_t i = 0; i < l.shape.size(); ++i)
    if (a.shape(i) != l.shape[i] || a.strides(i) != l.strides[i]) return nullptr;
  return p;
}

// The Python type of a pushed value is the node's port type (its `type` param).
Packet packet_from_python(const py::handle& value, const PortType& port, std::int64_t seq) {
  if (port.cpp_type == std::type_index(typeid(cv::Mat))) {
    py::array a = py::array::ensure(value);
    if (!a) throw py::type_error("push: a '" + port.name + "' is pushed as a numpy array");
    // Packets are immutable, so a packet's own image given back shares its pixels.
    if (const Packet* same = packet_of(a)) return Packet::make<cv::Mat>(same->get<cv::Mat>(), seq, 0);
    int depth = depth_of(a.dtype());
    if (depth < 0 || a.ndim() < 2 || a.ndim() > 3 || (a.ndim() == 3 && (a.shape(2) < 1 || a.shape(2) > 4)))
      throw py::type_error("push: a '" + port.name + "' image as a rows x cols [x channels] array of a numeric "
                           "dtype, got shape " + py::str(a.attr("shape")).cast<std::string>() + " of " +
                           py::str(a.dtype()).cast<std::string>());
    int channels = a.ndim() == 3 ? static_cast<int>(a.shape(2)) : 1;
    cv::Mat m(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_MAKETYPE(depth, channels));
    // One copy into memory the packet owns: the array may change after the push returns.
    py::array contiguous = py::array::ensure(a, py::array::c_style);
    std::memcpy(m.data, contiguous.data(), m.total() * m.elemSize());
    return Packet::make<cv::Mat>(std::move(m), seq, 0);
  }
  if (port.cpp_type == std::type_index(typeid(std::int64_t)))
    return Packet::make<std::int64_t>(value.cast<std::int64_t>(), seq, 0);
  if (port.cpp_type == std::type_index(typeid(double))) return Packet::make<double>(value.cast<double>(), seq, 0);
  // The struct types (spheres, markers, ...) as the dicts and lists a tap gives them.
  if (std::optional<Packet> p = packet_from_json(port, from_python(value, port.name), seq, 0)) return std::move(*p);
  throw py::type_error("push: '" + port.name +
                       "' values cannot be made in Python (images, masks, disparity, depth, points3d, int, "
                       "scalar, blobs2d, spheres3d, markers and events can)");
}

// ---- Python nodes: a class registered with mxr.register, used as "py.<name>" ----

// The firing as a Python node sees it: ctx.seq, ctx.capture, ctx.inputs["name"] (a value
// as a tap gives it, None when absent), ctx.emit("name", value), ctx.connected("name").
struct PyFiring {
  Context* ctx = nullptr;  // valid during one process() call
  const NodeSpec* spec = nullptr;
  const std::vector<const PortType*>* in_types = nullptr;
  const std::vector<const PortType*>* out_types = nullptr;

  Context& live() const {
    if (!ctx) throw Error("a node's ctx is only valid inside its process()");
    return *ctx;
  }
  py::dict inputs() const {
    py::dict d;
    for (std::size_t i = 0; i < spec->inputs.size(); ++i) {
      const PortSpec& in = spec->inputs[i];
      const Packet* p = live().packet(static_cast<int>(i));
      d[py::str(in.name)] = p ? PyPacket::of(*p, (*in_types)[i]).value : py::none();
    }
    return d;
  }
  int output(const char* what, const std::string& name) const {
    const PortSpec* out = spec->find_output(name);
    if (!out) throw Error(std::string(what) + ": no output '" + name + "'");
    return static_cast<int>(out - spec->outputs.data());
  }
  bool connected(const std::string& name) const { return live().output_connected(output("connected", name)); }
  void emit(const std::string& name, const py::object& value) {
    const int index = output("emit", name);
    Context& c = live();
    c.emit_packet(index, packet_from_python(value, *(*out_types)[index], c.seq()).restamped(c.seq(), c.capture()));
  }
};

// Taking the GIL on a thread Python has not seen makes a Python thread state, and
// pybind11 deletes it again when the GIL is let go: for a pool thread, once per firing. A
// thread that runs Python nodes keeps one for its life instead (to the end of the run).
void keep_thread_state() {
  struct Kept {
    PyGILState_STATE state = PyGILState_Ensure();
    PyThreadState* saved = PyEval_SaveThread();
    ~Kept() {
      if (_Py_IsFinalizing()) return;  // the interpreter is gone with its thread states
      PyEval_RestoreThread(saved);
      PyGILState_Release(state);
    }
  };
  thread_local Kept kept;
}

// A node whose open / process / close are a Python object's methods. Every call takes the
// GIL; the loader puts py.* nodes in a partition of their own with one thread, so no C++
// partition's thread ever waits for the GIL.
class PythonNode : public Node {
 public:
  PythonNode(py::object cls, const NodeSpec* spec) : cls_(std::move(cls)), spec_(spec) {}
  ~PythonNode() override {
    py::gil_scoped_acquire locked;
    instance_ = process_ = close_ = cls_ = py::object();
  }

  void open(const Params& params, OpenContext&) override {
    py::gil_scoped_acquire locked;
    call([&] {
      instance_ = cls_();
      if (py::hasattr(instance_, "open")) instance_.attr("open")(to_python(params.all()));
      if (py::hasattr(instance_, "process")) process_ = instance_.attr("process");
      if (py::hasattr(instance_, "close")) close_ = instance_.attr("close");
    });
    for (const auto& in : spec_->inputs) in_types_.push_back(registry().port_types().find(in.type));
    for (const auto& out : spec_->outputs) out_types_.push_back(registry().port_types().find(out.type));
  }
  void process(Context& ctx) override { fire(ctx, process_); }
  void close(Context& ctx) override { fire(ctx, close_); }

 private:
  void fire(Context& ctx, const py::object& method) {
    keep_thread_state();
    py::gil_scoped_acquire locked;
    if (!method) return;
    auto pyctx = std::make_shared<PyFiring>(PyFiring{&ctx, spec_, &in_types_, &out_types_});
    call([&] { method(pyctx); });
    pyctx->ctx = nullptr;  // a ctx kept by the node is dead after the call
  }
  // A Python exception becomes an mxr::Error (the runtime adds node id, type and seq):
  // its type, message and the innermost frame.
  template <class F>
  void call(F&& f) {
    try {
      f();
    } catch (py::error_already_set& e) {
      throw Error(e.what());
    }
  }

  py::object cls_, instance_, process_, close_;  // the bound methods, looked up once
  const NodeSpec* spec_;
  std::vector<const PortType*> in_types_, out_types_;
};

std::optional<ParamKind> param_kind(const std::string& name) {
  for (ParamKind k : {ParamKind::Int, ParamKind::Float, ParamKind::Bool, ParamKind::String, ParamKind::IntArray,
                      ParamKind::FloatArray, ParamKind::Json, ParamKind::InputPath, ParamKind::OutputPath})
    if (name == to_string(k)) return k;
  return std::nullopt;
}

// mxr.register(cls): cls.type = "py.<name>", cls.inputs / cls.outputs = {name: port type},
// cls.params = {name: (kind, default, doc)}, the doc from its docstring.
py::object register_node(py::object cls) {
  std::string type = py::str(cls.attr("type"));
  if (type.rfind("py.", 0) != 0 || type.size() <= 3)
    throw py::value_error("mxr.register: a Python node's type is \"py.<name>\", got \"" + type + "\"");
  py::object doc = cls.attr("__doc__");
  NodeSpec s(type, doc.is_none() ? "" : py::str(doc).cast<std::string>());
  auto ports = [&](const char* attr) {
    std::vector<std::pair<std::string, std::string>> out;
    if (py::hasattr(cls, attr))
      for (auto [name, port_type] : cls.attr(attr).cast<py::dict>())
        out.emplace_back(py::str(name).cast<std::string>(), py::str(port_type).cast<std::string>());
    return out;
  };
  auto port_type = [&](const std::string& name, const std::string& t) {
    const PortType* p = registry().port_types().find(t);
    if (!p) throw py::value_error("mxr.register: " + type + ": port '" + name + "' has no port type '" + t + "'");
    return p;
  };
  int i = 0;
  for (const auto& [name, t] : ports("inputs")) {
    const PortType* p = port_type(name, t);
    if (t == kAnyType) throw py::value_error("mxr.register: " + type + ": input '" + name + "' needs a port type, not 'any'");
    s.input(In<Packet>{i++, name.c_str()}, t, "");
    s.inputs.back().cpp_type = p->cpp_type;
  }
  i = 0;
  for (const auto& [name, t] : ports("outputs")) {
    const PortType* p = port_type(name, t);
    // A struct type can be emitted when its JSON view reads back: an empty list does for each.
    if (p->cpp_type != std::type_index(typeid(cv::Mat)) && p->cpp_type != std::type_index(typeid(std::int64_t)) &&
        p->cpp_type != std::type_index(typeid(double)) && !packet_from_json(*p, json::array(), 0, 0))
      throw py::value_error("mxr.register: " + type + ": output '" + name + "' of type '" + t +
                            "': Python nodes emit images, masks, disparity, depth, points3d, int, scalar, "
                            "blobs2d, spheres3d, markers or events");
    s.output(Out<Packet>{i++, name.c_str()}, t, "");
    s.outputs.back().cpp_type = p->cpp_type;
  }
  if (py::hasattr(cls, "params"))
    for (auto [name, declared] : cls.attr("params").cast<py::dict>()) {
      std::string n = py::str(name);
      auto t = declared.cast<py::tuple>();
      if (t.size() != 3) throw py::value_error("mxr.register: " + type + ": param '" + n + "' is (kind, default, doc)");
      std::string kind = py::str(t[0]);
      auto k = param_kind(kind);
      if (!k) throw py::value_error("mxr.register: " + type + ": param '" + n + "' has no kind '" + kind + "'");
      s.param(n, *k, from_python(t[1], n), py::str(t[2]));
    }
  PyObject* klass = cls.inc_ref().ptr();  // registered types live as long as the process
  registry().add_erased(NodeType{s, [klass, type] {
    py::gil_scoped_acquire locked;
    return std::unique_ptr<Node>(new PythonNode(py::reinterpret_borrow<py::object>(klass), &registry().find(type)->spec));
  }});
  return cls;
}

// Python nodes run in a partition of their own, one thread: the only thread of the graph
// that takes the GIL.
void isolate_python_nodes(Graph& g) {
  int partition = -1;
  for (auto& n : g.nodes) {
    if (n.type->spec.type.rfind("py.", 0) != 0) continue;
    if (partition < 0) {
      std::string name = "python";
      while (std::any_of(g.partitions.begin(), g.partitions.end(), [&](const PartitionSpec& p) { return p.name == name; }))
        name += "_";
      g.partitions.push_back({name, 1, false});
      partition = static_cast<int>(g.partitions.size()) - 1;
    }
    n.partition = partition;
  }
}

const char* state_name(Pipeline::State s) {
  switch (s) {
    case Pipeline::State::Loaded: return "loaded";
    case Pipeline::State::Running: return "running";
    case Pipeline::State::Succeeded: return "succeeded";
    case Pipeline::State::Failed: return "failed";
  }
  return "?";
}

// A loaded and checked graph, and its one run.
class PyGraph {
 public:
  explicit PyGraph(Graph graph) : graph_(std::move(graph)) { isolate_python_nodes(graph_); }
  // A run still going is stopped and waited for, without the GIL (its nodes may need it).
  ~PyGraph() {
    py::gil_scoped_release unlocked;
    pipeline_.reset();
  }

  static std::unique_ptr<PyGraph> load(const std::string& path, const std::optional<py::dict>& set) {
    auto overrides = overrides_from(set);
    try {
      return std::make_unique<PyGraph>(load_graph_file(path, registry(), overrides));
    } catch (const GraphError& e) {
      raise_graph_error(e, path);
    }
  }

  // A dict is written out as indented JSON text first, so a problem's line:col points
  // into that text; its pointer is what names the place in the dict.
  static std::unique_ptr<PyGraph> from_json(const py::object& document, const std::optional<py::dict>& set,
                                            const std::string& file) {
    std::string text = py::isinstance<py::str>(document) ? document.cast<std::string>()
                                                         : from_python(document, "").dump(2);
    auto overrides = overrides_from(set);
    try {
      return std::make_unique<PyGraph>(load_graph_text(text, file, registry(), overrides));
    } catch (const GraphError& e) {
      raise_graph_error(e, file);
    }
  }

  const Graph& graph() const { return graph_; }

  py::list nodes() const {
    py::list out;
    for (const auto& n : graph_.nodes) {
      py::dict d;
      d["id"] = n.id;
      d["type"] = n.type->spec.type;
      d["partition"] = graph_.partitions[n.partition].name;
      out.append(d);
    }
    return out;
  }

  std::shared_ptr<PyTap> tap(const std::string& output, int capacity, const std::string& policy) {
    if (pipeline_) throw Error("tap '" + output + "': taps are made before the run");
    auto p = queue_policy(policy);
    if (!p) throw py::value_error("tap '" + output + "': policy is block, drop_oldest or latest, not '" + policy + "'");
    if (capacity < 1) throw py::value_error("tap '" + output + "': capacity must be at least 1");
    auto t = std::make_shared<PyTap>();
    t->output = output;
    t->queue = QueueSpec{capacity, *p};
    t->port = registry().port_types().find(output_type(output));
    taps_.push_back(t);
    return t;
  }

  // Every node builds and opens (files, devices, shapes) in a pipeline that is then
  // dropped unrun: what loading cannot check. Raises mxr.Error naming the node.
  void validate() const {
    py::gil_scoped_release unlocked;
    Pipeline(graph_).open();
  }

  void start(std::optional<std::int64_t> frames) {
    Pipeline& p = make_pipeline(frames);
    py::gil_scoped_release unlocked;
    p.start();
  }

  void run(std::optional<std::int64_t> frames) {
    start(frames);
    wait(std::nullopt);
  }

  void stop() {
    if (!pipeline_) return;
    py::gil_scoped_release unlocked;
    pipeline_->stop();
  }

  // True once the run has ended (raising mxr.Error if it failed), false after `timeout`
  // seconds. Ctrl-C while waiting stops the run, waits for it to drain, and raises
  // KeyboardInterrupt.
  bool wait(std::optional<double> timeout) {
    Pipeline& p = started("wait");
    auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout.value_or(0));
    for (;;) {
      bool ended;
      {
        py::gil_scoped_release unlocked;
        auto slice = timeout ? std::min<std::chrono::nanoseconds>(
                                   kSignalPoll, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                                    until - std::chrono::steady_clock::now()))
                             : kSignalPoll;
        ended = p.wait_for(std::max<std::chrono::nanoseconds>(slice, std::chrono::nanoseconds(0)));
      }
      if (ended) break;
      if (PyErr_CheckSignals() != 0) {
        py::error_already_set interrupted;
        {
          py::gil_scoped_release unlocked;
          p.stop();
          p.wait_for(Pipeline::kForever);
        }
        throw interrupted;
      }
      if (timeout && std::chrono::steady_clock::now() >= until) return false;
    }
    if (p.state() == Pipeline::State::Failed) throw Error(p.error());
    return true;
  }

  std::string state() const { return pipeline_ ? state_name(pipeline_->state()) : "loaded"; }

  py::object stats() const {
    json j;
    {
      py::gil_scoped_release unlocked;
      j = started("stats").stats().to_json();
    }
    return to_python(j);
  }

  // Feeds source.push node `node`: True once the packet is in its inbox, False if a full
  // `block` inbox made no room within `timeout` seconds; mxr.Error once its stream ended.
  bool push(const std::string& node, const py::object& value, std::optional<std::int64_t> seq,
            std::optional<double> timeout) {
    Pipeline& p = started("push");
    int n = graph_.find_node(node);
    if (n < 0 || graph_.nodes[n].type->spec.type != "source.push")
      throw Error("push: no source.push node '" + node + "' in " + graph_.file);
    const PortType* port = registry().port_types().find(graph_.output_type({n, 0}));
    Packet packet;
    try {
      packet = packet_from_python(value, *port, seq.value_or(-1));
    } catch (const Error& e) {
      throw Error("push into '" + node + "': " + e.what());
    }
    auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout.value_or(0));
    for (;;) {
      PushResult result;
      {
        py::gil_scoped_release unlocked;
        result = p.push(node, packet, kSignalPoll);
      }
      if (result == PushResult::Pushed) return true;
      if (result == PushResult::Ended) throw Error("push: the stream of '" + node + "' has ended");
      check_signals();
      if (timeout && std::chrono::steady_clock::now() >= until) return false;
    }
  }

  void end_stream(const std::string& node) { started("end_stream").end_stream(node); }

 private:
  std::string output_type(const std::string& output) const {
    auto dot = output.find('.');
    int n = dot == std::string::npos ? -1 : graph_.find_node(output.substr(0, dot));
    if (n < 0) throw Error("tap: expected \"node.port\" naming a node of " + graph_.file + ", got \"" + output + "\"");
    const auto& outs = graph_.nodes[n].type->spec.outputs;
    for (std::size_t i = 0; i < outs.size(); ++i)
      if (outs[i].name == output.substr(dot + 1)) return graph_.output_type({n, static_cast<int>(i)});
    std::string names;
    for (const auto& o : outs) names += (names.empty() ? "" : ", ") + o.name;
    throw Error("tap: node '" + graph_.nodes[n].id + "' has no output '" + output.substr(dot + 1) + "' (" +
                (names.empty() ? "it has none" : "it has " + names) + ")");
  }

  Pipeline& make_pipeline(std::optional<std::int64_t> frames) {
    if (pipeline_) throw Error("a graph runs once: load it again to run it again");
    RunOptions options;
    options.max_frames = frames.value_or(-1);
    pipeline_ = std::make_unique<Pipeline>(graph_, options);
    for (const auto& t : taps_) t->tap = pipeline_->tap(t->output, t->queue);
    return *pipeline_;
  }

  Pipeline& started(const char* what) const {
    if (!pipeline_) throw Error(std::string(what) + ": the graph has not started (call start() or run() first)");
    return *pipeline_;
  }

  Graph graph_;
  std::vector<std::shared_ptr<PyTap>> taps_;
  std::unique_ptr<Pipeline> pipeline_;
};

py::list node_types() {
  py::list out;
  for (const NodeType* t : registry().all()) out.append(to_python(t->spec.describe()));
  return out;
}

py::object describe_type(const std::string& type) {
  const NodeType* t = registry().find(type);
  if (!t) throw py::key_error("unknown node type '" + type + "' (mxr.node_types() lists them)");
  return to_python(t->spec.describe());
}

}  // namespace
}  // namespace mxr

PYBIND11_MODULE(_mxr, m) {
  using namespace mxr;
  m.doc() = "mxr: load, check and run mxr dataflow graphs";
  use_partition_parallel_for();  // as graphrun does: OpenCV's loops follow the partitions

  static py::handle error = py::exception<Error>(m, "Error", PyExc_RuntimeError).release();
  g_graph_error = py::exception<GraphError>(m, "GraphError", error.ptr()).release();
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const GraphError& e) {
      raise_graph_error(e, "");
    } catch (const Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });

  py::class_<Problem>(m, "Problem", "One problem of a graph: where it is and what is wrong")
      .def_readonly("file", &Problem::file)
      .def_readonly("line", &Problem::line, "1-based; 0 when not in the file (a set= value)")
      .def_readonly("col", &Problem::col)
      .def_readonly("pointer", &Problem::pointer, "JSON pointer, \"/nodes/3/params/fps\"")
      .def_readonly("node", &Problem::node, "the node's id, \"\" when about no one node")
      .def_readonly("message", &Problem::message, "what is wrong, without where")
      .def("__str__", [](const Problem& p) { return p.text; })
      .def("__repr__", [](const Problem& p) { return "<mxr.Problem " + p.text + ">"; });

  py::class_<PyPacket>(m, "Packet", "One packet from a tap: value, seq, capture time")
      .def_readonly("seq", &PyPacket::seq, "the frame index its source gave it")
      .def_readonly("capture", &PyPacket::capture, "capture time, steady-clock nanoseconds")
      .def_readonly("type", &PyPacket::type, "its port type (\"disparity\", \"spheres3d\")")
      .def_readonly("value", &PyPacket::value,
                    "images as read-only numpy arrays over the packet's pixels (mask: uint8 2-D, "
                    "disparity and depth: float32 2-D, image.bgr8: uint8 rows x cols x 3); other "
                    "values as their port type's JSON (dicts and lists)")
      .def_readonly("data_address", &PyPacket::data_address, "an image's first pixel in C++, 0 for other values")
      .def("__repr__", [](const PyPacket& p) {
        return "<mxr.Packet " + p.type + " seq=" + std::to_string(p.seq) + ">";
      });

  py::class_<PyTap, std::shared_ptr<PyTap>>(m, "Tap", "Packets from one output port of a running graph")
      .def("__iter__", [](std::shared_ptr<PyTap> t) { return t; })
      .def("__next__", &PyTap::next, "the next packet; StopIteration once the stream has ended")
      .def("close", [](PyTap& t) { t.attached().close(); }, "done reading: the tap drops from now on")
      .def_readonly("output", &PyTap::output)
      .def_property_readonly("offered", [](PyTap& t) { return t.attached().offered(); })
      .def_property_readonly("dropped", [](PyTap& t) { return t.attached().dropped(); });

  py::class_<PyGraph>(m, "Graph", "A graph file, loaded and checked, and its one run")
      .def_static("load", &PyGraph::load, py::arg("path"), py::arg("set") = py::none(),
                  "Loads and checks a graph file; set={\"cam.fps\": 30} overrides params. "
                  "Raises mxr.GraphError with every problem.")
      .def_static("from_json", &PyGraph::from_json, py::arg("document"), py::arg("set") = py::none(),
                  py::arg("file") = "<json>",
                  "As load, from a dict or JSON text; `file` names it in messages (and is "
                  "the folder relative input paths resolve against).")
      .def_property_readonly("name", [](const PyGraph& g) { return g.graph().name; })
      .def_property_readonly("doc", [](const PyGraph& g) { return g.graph().doc; })
      .def_property_readonly("file", [](const PyGraph& g) { return g.graph().file; })
      .def_property_readonly("nodes", &PyGraph::nodes, "[{id, type, partition}], in file order")
      .def_property_readonly("document", [](const PyGraph& g) { return to_python(g.graph().document); },
                             "the document as loaded, set= values applied")
      .def("validate", &PyGraph::validate,
           "Builds and opens every node in a pipeline that is dropped unrun: raises mxr.Error "
           "naming the node that cannot open (a missing file, a camera that is not there)")
      .def("tap", &PyGraph::tap, py::arg("output"), py::arg("capacity") = kDefaultQueueCapacity,
           py::arg("policy") = "latest",
           "A tap on output \"node.port\", before the run. policy: latest / drop_oldest never "
           "slow the graph (packets not read in time are dropped and counted); block is lossless "
           "(the producer waits for the reader)")
      .def("start", &PyGraph::start, py::arg("frames") = py::none(),
           "Opens every node and runs the graph on a thread of its own; frames caps every source")
      .def("run", &PyGraph::run, py::arg("frames") = py::none(),
           "start() and wait(): blocks until the run ends; Ctrl-C stops it, lets it drain and "
           "raises KeyboardInterrupt")
      .def("stop", &PyGraph::stop, "Sources end their streams now; the graph drains (any thread)")
      .def("wait", &PyGraph::wait, py::arg("timeout") = py::none(),
           "Until the run ends (True) or `timeout` seconds pass (False); raises mxr.Error if it failed")
      .def_property_readonly("state", &PyGraph::state, "loaded, running, succeeded or failed")
      .def("stats", &PyGraph::stats, "The run's stats, also while it runs (graphrun --stats-json)")
      .def("push", &PyGraph::push, py::arg("node"), py::arg("value"), py::arg("seq") = py::none(),
           py::arg("timeout") = py::none(),
           "Feeds source.push node `node` (after start): a numpy array for image types, a "
           "number for int / scalar. A full `block` inbox waits for room (back-pressure) up to "
           "`timeout` seconds (False if none came); raises mxr.Error once its stream ended")
      .def("end_stream", &PyGraph::end_stream, py::arg("node"),
           "That source.push node's stream ends once what was pushed has been emitted");

  py::class_<PyFiring, std::shared_ptr<PyFiring>>(m, "Context", "A Python node's view of one firing")
      .def_property_readonly("seq", [](const PyFiring& c) { return c.live().seq(); })
      .def_property_readonly("capture", [](const PyFiring& c) { return c.live().capture(); })
      .def_property_readonly("inputs", &PyFiring::inputs,
                             "{input name: value} as a tap gives it (None where none arrived)")
      .def("emit", &PyFiring::emit, py::arg("output"), py::arg("value"),
           "Emits on an output, with this firing's seq and capture time (arrays are copied)")
      .def("connected", &PyFiring::connected, py::arg("output"),
           "Whether an edge or a tap reads that output: work for an output no one reads can be left out");
  m.def("register", &register_node, py::arg("cls"),
        "Registers a Python node class (usable as a decorator): type = \"py.<name>\", "
        "inputs / outputs = {name: port type}, params = {name: (kind, default, doc)}, and "
        "process(self, ctx); open(self, params) and close(self, ctx) if it needs them");

  m.def("node_types", &node_types, "Every node type's ports and params (graphrun nodes --json)");
  m.def("describe", &describe_type, py::arg("type"), "One node type's ports and params (graphrun describe --json)");
}
