// A user's own capture as a perception::DepthCapture, for `hcm detect`: a 16-bit depth PNG with its camera,
// or a PLY point cloud splatted into the depth image of a virtual pinhole camera.
//
// Depth PNG + camera JSON: the PNG holds depth in mm · depth_scale per unit (BOP convention; 0 = no
// return). The JSON is one of
//   {"fx":…, "fy":…, "cx":…, "cy":…, "width":…, "height":…, "depth_scale":…}   (BOP camera.json)
//   {"cam_K": [9 numbers, row-major], "depth_scale":…, "cam_R_w2c": […], "cam_t_w2c": [mm]}  (one image)
//   {"<im_id>": {cam_K, depth_scale, …}, …}  (BOP scene_camera.json: the entry of the PNG's number)
// cam_R_w2c / cam_t_w2c, when given, place the camera in the world (X_WS); otherwise world = camera.
//
// PLY cloud (ASCII or binary, through PCL): vertex x, y, z in `unit_scale` × metres (1e-3 for mm), normals
// optional (normalised and turned toward the sensor; the detector estimates its own from the depth image).
// Organised clouds (obj_info width/height, misses as NaN) and unorganised ones are both accepted: the
// non-finite points are dropped and the rest splatted into a virtual camera at the cloud's origin, looking
// along +z when most points lie at z > 0 and along −z otherwise (a scanner's frame); its focal length puts
// about one point per pixel over the cloud's angular extent, its image covers the cloud (at most 2048 px a
// side).
// The cloud's frame is the world.
//
// Errors: std::runtime_error naming the file and what is wrong.
#pragma once

#include <Eigen/Geometry>
#include <string>

#include "hcm/perception/point_cloud.hpp"
#include "hcm/perception/work_detector.hpp"

namespace hcm::apps {

perception::DepthCapture ReadDepthCapture(const std::string& depth_png, const std::string& camera_json);

struct CloudCapture {
  perception::DepthCapture capture;  // X_WS: the virtual camera in the cloud's frame
  perception::PointCloud cloud_W;    // the finite points (and normals), metres, in the cloud's frame
  bool organised = false;            // the file said width × height
  int organised_width = 0, organised_height = 0;
};
CloudCapture ReadCloudCapture(const std::string& cloud_ply, double unit_scale);

// Detector settings for a kind of capture: "bin" (the simulated cell's: grasps within 40° of vertical) or
// "scan" (a whole scene from a scanner, as the real-data test: holes from the splatting and neighbours
// touching the part, so support ≥ 0.6, inliers ≥ 0.2, no outline test, 1500 refinement points, grasps at
// any tilt). Throws std::invalid_argument for another name.
perception::WorkDetectorConfig DetectorPreset(const std::string& name);

}  // namespace hcm::apps
