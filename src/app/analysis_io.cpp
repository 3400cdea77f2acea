// Files of the analysis commands (see analysis_io.h).
#include "app/analysis_io.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/videoio.hpp>

namespace physface {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string num(double v) {
  std::ostringstream s;
  s << std::setprecision(10) << v;
  return s.str();
}

json matrix_json(const Matrix2X& m) {
  json a = json::array();
  for (Index i = 0; i < m.cols(); ++i) a.push_back({m(0, i), m(1, i)});
  return a;
}

bool matrix_from_json(const json& a, Matrix2X* m) {
  if (!a.is_array()) return false;
  m->resize(2, static_cast<Index>(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) {
    const json& p = a[i];
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) return false;
    (*m)(0, static_cast<Index>(i)) = p[0].get<double>();
    (*m)(1, static_cast<Index>(i)) = p[1].get<double>();
  }
  return true;
}

Status parse_json_file(const std::string& path, json* out) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return Status::error(path + ": no such file");
  if (fs::is_directory(path, ec)) return Status::error(path + ": is a directory, expected a JSON file");
  if (!fs::is_regular_file(path, ec)) return Status::error(path + ": not a regular file, expected a JSON file");
  std::ifstream in(path);
  if (!in) return Status::error(path + ": cannot be read");
  try {
    *out = json::parse(in);
  } catch (const json::parse_error& e) {
    return Status::error(path + ": not valid JSON (" + one_line(e.what()) + ")");
  } catch (const std::exception& e) {
    return Status::error(path + ": cannot be read (" + one_line(e.what()) + ")");
  }
  return Status::success();
}

}  // namespace

Status read_contours_json(const std::string& path, std::vector<FeatureContour>* out) {
  json j;
  if (Status s = parse_json_file(path, &j); !s) return s;
  const json* list = nullptr;
  if (j.is_object() && j.contains("contours")) list = &j["contours"];
  else if (j.is_object() && j.contains("frames") && j["frames"].is_array() && !j["frames"].empty() &&
           j["frames"][0].is_object() && j["frames"][0].contains("contours"))
    list = &j["frames"][0]["contours"];  // a contours-per-frame file: its first frame
  if (!list || !list->is_array()) return Status::error(path + ": expected {\"contours\": [...]}");
  out->clear();
  for (std::size_t k = 0; k < list->size(); ++k) {
    const json& c = (*list)[k];
    const std::string where = path + ": contours[" + std::to_string(k) + "]";
    if (!c.is_object()) return Status::error(where + ": expected an object with name, closed and points");
    FeatureContour fc;
    if (!c.contains("name") || !c["name"].is_string()) return Status::error(where + ": name: expected a string");
    fc.name = c["name"].get<std::string>();
    if (c.contains("closed")) {
      if (!c["closed"].is_boolean()) return Status::error(where + " (" + fc.name + "): closed: expected true or false");
      fc.closed = c["closed"].get<bool>();
    }
    if (!c.contains("points") || !matrix_from_json(c["points"], &fc.points))
      return Status::error(where + " (" + fc.name + "): points: expected [[x, y], ...] numbers");
    for (const auto& [key, value] : c.items()) {
      (void)value;
      if (key != "name" && key != "closed" && key != "points")
        return Status::error(where + " (" + fc.name + "): " + key + ": unknown key (name, closed, points)");
    }
    out->push_back(std::move(fc));
  }
  return Status::success();
}

std::string contours_json(const std::vector<FeatureContour>& contours, int indent) {
  json a = json::array();
  for (const FeatureContour& c : contours) a.push_back({{"name", c.name}, {"closed", c.closed}, {"points", matrix_json(c.points)}});
  return json{{"contours", a}}.dump(indent) + "\n";
}

std::string csv_text(const CsvTable& t) {
  std::ostringstream s;
  for (std::size_t i = 0; i < t.header.size(); ++i) s << (i ? "," : "") << t.header[i];
  s << "\n";
  for (const auto& row : t.rows) {
    for (std::size_t i = 0; i < row.size(); ++i) {
      if (i) s << ",";
      if (std::isfinite(row[i])) s << num(row[i]);
    }
    s << "\n";
  }
  return s.str();
}

Status read_csv(const std::string& path, CsvTable* out) {
  std::ifstream in(path);
  if (!in) return Status::error(path + ": cannot be read");
  std::string line;
  if (!std::getline(in, line)) return Status::error(path + ": empty");
  out->header.clear();
  out->rows.clear();
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) out->header.push_back(cell);
  }
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      if (cell.empty()) {
        row.push_back(std::nan(""));
        continue;
      }
      try {
        std::size_t used = 0;
        row.push_back(std::stod(cell, &used));
        if (used != cell.size()) throw std::invalid_argument(cell);
      } catch (const std::exception&) {
        return Status::error(path + ":" + std::to_string(n) + ": '" + cell + "' is not a number");
      }
    }
    if (row.size() < out->header.size()) row.resize(out->header.size(), std::nan(""));
    if (row.size() != out->header.size())
      return Status::error(path + ":" + std::to_string(n) + ": " + std::to_string(row.size()) + " cells for " +
                           std::to_string(out->header.size()) + " columns");
    out->rows.push_back(std::move(row));
  }
  return Status::success();
}

std::string camera_json(const CameraFile& c) {
  const Camera& cam = c.view.camera;
  json j{{"scene", c.scene},
         {"width", c.view.width},
         {"height", c.view.height},
         {"camera",
          {{"target", {cam.target.x(), cam.target.y(), cam.target.z()}},
           {"azimuth_deg", cam.azimuth_deg},
           {"elevation_deg", cam.elevation_deg},
           {"distance", cam.distance},
           {"fov_deg", cam.fov_deg}}},
         {"head_centre", {c.head_centre.x(), c.head_centre.y()}},
         {"coordinates", "pixels, x right, y down, pixel centres at integer coordinates"}};
  return j.dump(1) + "\n";
}

Status read_camera_json(const std::string& path, CameraFile* out) {
  json j;
  if (Status s = parse_json_file(path, &j); !s) return s;
  try {
    out->scene = j.at("scene").get<std::string>();
    out->view.width = j.at("width").get<int>();
    out->view.height = j.at("height").get<int>();
    const json& c = j.at("camera");
    const auto t = c.at("target").get<std::vector<double>>();
    if (t.size() != 3) throw std::invalid_argument("target");
    out->view.camera.target = Vec3(t[0], t[1], t[2]);
    out->view.camera.azimuth_deg = c.at("azimuth_deg").get<double>();
    out->view.camera.elevation_deg = c.at("elevation_deg").get<double>();
    out->view.camera.distance = c.at("distance").get<double>();
    out->view.camera.fov_deg = c.at("fov_deg").get<double>();
    const auto h = j.at("head_centre").get<std::vector<double>>();
    if (h.size() != 2) throw std::invalid_argument("head_centre");
    out->head_centre = Eigen::Vector2d(h[0], h[1]);
  } catch (const std::exception& e) {
    return Status::error(path + ": not a synth-video camera file (" + std::string(e.what()) + ")");
  }
  std::string why;
  if (!out->view.camera.is_valid(&why)) return Status::error(path + ": camera: " + why);
  if (out->view.width < 16 || out->view.height < 16) return Status::error(path + ": width and height must be >= 16");
  return Status::success();
}

Status write_response_cache(const std::string& path, const FeatureResponse& r, const CameraFile& key,
                            const std::string& features) {
  json params = json::array();
  for (const EstimatorParameter& p : r.params) params.push_back({{"name", p.name}, {"lower", p.lower}, {"upper", p.upper}, {"jaw", p.is_jaw}});
  json contours = json::array();
  for (const ResponseContour& c : r.contours) {
    json lin = json::array(), quad = json::array();
    for (const Matrix2X& m : c.linear) lin.push_back(matrix_json(m));
    for (const Matrix2X& m : c.quadratic) quad.push_back(matrix_json(m));
    contours.push_back({{"name", c.name}, {"closed", c.closed}, {"rest", matrix_json(c.rest)}, {"linear", lin}, {"quadratic", quad}});
  }
  json j{{"key", json::parse(camera_json(key))},
         {"features", features},
         {"params", params},
         {"width", r.width},
         {"height", r.height},
         {"head_centre", {r.head_centre.x(), r.head_centre.y()}},
         {"contours", contours}};
  return write_text_file(path, j.dump() + "\n");
}

Status check_response_cache_path(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return Status::success();
  json j;
  if (Status s = parse_json_file(path, &j); !s)
    return Status::error(s.message + "; --response names a file that is not a physface response cache, refusing to overwrite it");
  if (!j.is_object() || !j.contains("key") || !j.contains("params") || !j.contains("contours"))
    return Status::error(path + ": not a physface response cache (no key, params and contours); refusing to overwrite it");
  return Status::success();
}

Status read_response_cache(const std::string& path, const CameraFile& key, const std::string& features,
                           const std::vector<EstimatorParameter>& params, FeatureResponse* out) {
  json j;
  if (Status s = parse_json_file(path, &j); !s) return s;
  try {
    if (j.at("key") != json::parse(camera_json(key))) return Status::error(path + ": made for another scene or camera");
    if (!j.contains("features") || j.at("features") != features) return Status::error(path + ": made for other feature outlines");
    FeatureResponse r;
    for (const json& p : j.at("params"))
      r.params.push_back({p.at("name").get<std::string>(), p.at("lower").get<double>(), p.at("upper").get<double>(),
                          p.at("jaw").get<bool>()});
    if (r.params.size() != params.size()) return Status::error(path + ": made for another muscle set");
    for (std::size_t i = 0; i < params.size(); ++i)
      if (r.params[i].name != params[i].name || r.params[i].upper != params[i].upper)
        return Status::error(path + ": made for another muscle set");
    r.width = j.at("width").get<int>();
    r.height = j.at("height").get<int>();
    const auto h = j.at("head_centre").get<std::vector<double>>();
    r.head_centre = Eigen::Vector2d(h.at(0), h.at(1));
    for (const json& c : j.at("contours")) {
      ResponseContour rc;
      rc.name = c.at("name").get<std::string>();
      rc.closed = c.at("closed").get<bool>();
      if (!matrix_from_json(c.at("rest"), &rc.rest)) throw std::invalid_argument("rest");
      for (const json& m : c.at("linear")) {
        rc.linear.emplace_back();
        if (!matrix_from_json(m, &rc.linear.back())) throw std::invalid_argument("linear");
      }
      for (const json& m : c.at("quadratic")) {
        rc.quadratic.emplace_back();
        if (!matrix_from_json(m, &rc.quadratic.back())) throw std::invalid_argument("quadratic");
      }
      r.contours.push_back(std::move(rc));
    }
    std::string why;
    if (!r.is_valid(&why)) return Status::error(path + ": " + why);
    *out = std::move(r);
  } catch (const std::exception& e) {
    return Status::error(path + ": not a response cache (" + std::string(e.what()) + ")");
  }
  return Status::success();
}

Status read_frames(const std::string& input, int max_frames, std::vector<cv::Mat>* frames, double* fps,
                   std::string* frame_dir) {
  frames->clear();
  *fps = 25.0;
  std::error_code ec;
  if (!fs::exists(input, ec)) return Status::error(input + ": no such file or directory");
  auto check_size = [&](const cv::Mat& m, std::size_t k, const std::string& what) {
    if (frames->empty()) return Status::success();
    const cv::Mat& f = frames->front();
    if (m.cols != f.cols || m.rows != f.rows)
      return Status::error(what + ": frame " + std::to_string(k) + " is " + std::to_string(m.cols) + "x" +
                           std::to_string(m.rows) + ", frame 0 is " + std::to_string(f.cols) + "x" + std::to_string(f.rows) +
                           " (all frames must have one size)");
    return Status::success();
  };
  if (fs::is_directory(input, ec)) {
    fs::path dir = input;
    if (fs::is_directory(dir / "frames", ec)) dir /= "frames";
    *frame_dir = dir.string();
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      if (!e.is_regular_file()) continue;
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
      if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff" ||
          ext == ".pgm" || ext == ".ppm")
        files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) return Status::error(dir.string() + ": no image frames (png, jpg, bmp, tif, pgm) in the folder");
    for (std::size_t k = 0; k < files.size(); ++k) {
      if (max_frames > 0 && static_cast<int>(k) >= max_frames) break;
      cv::Mat m = cv::imread(files[k].string(), cv::IMREAD_GRAYSCALE);
      if (m.empty()) return Status::error(files[k].string() + ": cannot be read as an image (frame " + std::to_string(k) + ")");
      if (Status s = check_size(m, k, files[k].string()); !s) return s;
      frames->push_back(m);
    }
    return Status::success();
  }
  *frame_dir = "";
  cv::VideoCapture cap;
  {
    // FFmpeg and GStreamer print their own diagnostics on stderr when a file is not a video; the
    // user gets our one line instead, so their stderr is muted while the file is probed
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    std::fflush(stderr);
    const int saved = dup(STDERR_FILENO);
    const int null_fd = open("/dev/null", O_WRONLY);
    if (saved >= 0 && null_fd >= 0) dup2(null_fd, STDERR_FILENO);
    try {
      cap.open(input, cv::CAP_FFMPEG);
      if (!cap.isOpened()) cap.open(input, cv::CAP_ANY);
    } catch (const cv::Exception&) {
    }
    std::fflush(stderr);
    if (saved >= 0) {
      dup2(saved, STDERR_FILENO);
      close(saved);
    }
    if (null_fd >= 0) close(null_fd);
  }
  if (!cap.isOpened()) return Status::error(input + ": cannot be opened as a video (or image folder)");
  const double rate = cap.get(cv::CAP_PROP_FPS);
  if (rate > 0 && rate < 1000) *fps = rate;
  for (std::size_t k = 0;; ++k) {
    if (max_frames > 0 && static_cast<int>(k) >= max_frames) break;
    cv::Mat m;
    if (!cap.read(m) || m.empty()) break;
    cv::Mat g;
    if (m.channels() == 3) cv::cvtColor(m, g, cv::COLOR_BGR2GRAY);
    else if (m.channels() == 4) cv::cvtColor(m, g, cv::COLOR_BGRA2GRAY);
    else g = m.clone();
    if (g.depth() != CV_8U) g.convertTo(g, CV_8U);
    if (Status s = check_size(g, k, input); !s) return s;
    frames->push_back(g);
  }
  if (frames->empty()) return Status::error(input + ": the video has no frames");
  return Status::success();
}

}  // namespace physface
