// interact.collision: collisions between the hand's bounding sphere and virtual objects
// (thesis 5.5: "the program monitors collisions between the hand sphere and the UI
// arrows"; 3.4: a bounding sphere "is the simplest bounding shape for collision
// detection in 3D space"). Each virtual object is a bounding sphere too, carried by a
// marker's pose or fixed in the camera frame.
//
//   inputs:  spheres  spheres3d, hand spheres in the camera frame
//            markers  markers (optional, same seq): poses that carry the objects
//   outputs: events   per object: "enter" when a sphere starts touching it, "stay" while
//                     one does, "exit" when none does any more (or its marker is lost);
//                     Event.sphere is the nearest sphere, Event.distance its gap
//   params:  objects  [{"name": "left_arrow", "marker": 3, "offset": [-0.05, 0, -0.01],
//                       "radius": 0.02}, ...]: offset in the marker frame (x right,
//                     y down, z into the marker; z < 0 is in front), metres; without
//                     "marker" the offset is in the camera frame
//            margin   touching when centre distance - radii <= margin (metres)
//
//   {"id": "touch", "type": "interact.collision",
//    "params": {"objects": [{"name": "left_arrow", "marker": 3, "offset": [-0.05, 0, -0.01],
//                            "radius": 0.02}]}}
//
// The names are the render.scene object names, so the render highlights what is touched.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "nodes/types.hpp"
#include "runtime/node.hpp"

namespace mxr {

struct CollisionObject {
  std::string name;
  int marker = -1;  // -1: fixed in the camera frame
  cv::Vec3d offset{0, 0, 0};
  double radius = 0;
};

// Parses the `objects` param; throws mxr::Error naming the object and field.
std::vector<CollisionObject> parse_collision_objects(const json& objects);
std::string check_collision_objects(const json& objects);  // "" or the message

// The object's centre in the camera frame, or nothing when its marker is not seen.
std::optional<cv::Vec3d> object_centre(const CollisionObject& object, const Markers& markers);

// The nearest hand sphere to one object: its index (-1: no sphere, or the object is not
// seen) and the gap between the two spheres (negative: overlapping; NaN when none).
struct Contact {
  int sphere = -1;
  double distance = 0;
};
Contact nearest_sphere(const CollisionObject& object, const Spheres3d& spheres,
                       const Markers& markers);

// One frame of collision monitoring. `touching` (one flag per object) carries which
// objects were touched in the previous frame and is updated; events are appended.
void collision_events(const std::vector<CollisionObject>& objects, const Spheres3d& spheres,
                      const Markers& markers, double margin, std::vector<bool>& touching,
                      Events& events);

class CollisionDetector : public NodeBase<CollisionDetector> {
 public:
  static constexpr In<Spheres3d> kSpheres{0, "spheres"};
  static constexpr In<Markers> kMarkers{1, "markers"};
  static constexpr Out<Events> kEvents{0, "events"};
  static inline const Param<json> kObjects{"objects"};
  static inline const Param<double> kMargin{"margin"};
  static NodeSpec spec();

  void open(const Params& params, OpenContext& ctx) override;
  void process(Context& ctx) override;

 private:
  std::vector<CollisionObject> objects_;
  double margin_ = 0;
  std::vector<bool> touching_;
};

}  // namespace mxr
