#pragma once
// Files of the analysis commands: contour JSON, CSV tables, the synthetic camera, the model's
// response cache, input frames (video or image folder), and an output directory that appears only
// when everything in it has been written.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "app/analysis_model.h"
#include "app/output_files.h"

namespace physface {

/// {"contours": [{"name": "lips", "closed": true, "points": [[x, y], ...]}, ...]} (pixels, x right,
/// y down, pixel centres at integers). Errors name the file and the entry.
Status read_contours_json(const std::string& path, std::vector<FeatureContour>* out);
std::string contours_json(const std::vector<FeatureContour>& contours, int indent = 1);

/// A CSV table: a header row and numeric rows (NaN written as an empty cell).
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
};
std::string csv_text(const CsvTable& table);
/// Reads a numeric CSV with a header row.
Status read_csv(const std::string& path, CsvTable* out);

/// The synthetic camera: the view and the head rotation centre (camera.json).
struct CameraFile {
  AnalysisView view;
  Eigen::Vector2d head_centre = Eigen::Vector2d::Zero();
  std::string scene;
};
std::string camera_json(const CameraFile& c);
Status read_camera_json(const std::string& path, CameraFile* out);

/// The model's feature response with the view and the feature outlines (`features`, a key string)
/// it was computed for (cache file).
Status write_response_cache(const std::string& path, const FeatureResponse& r, const CameraFile& key,
                            const std::string& features);
/// Fails when `path` exists and is not a response cache this program wrote (any other file, a
/// directory): the cache may only ever replace its own kind of file.
Status check_response_cache_path(const std::string& path);
/// Fails (with a reason) when the file does not exist, is malformed or was made for another view,
/// scene, feature set or parameter set.
Status read_response_cache(const std::string& path, const CameraFile& key, const std::string& features,
                           const std::vector<EstimatorParameter>& params, FeatureResponse* out);

/// The frames of INPUT: a video file, a folder of images (png, jpg, bmp, tif, pgm; sorted by
/// name), or a synth-video directory (its frames/ folder). 8-bit grey. Fails on an unreadable or
/// empty input and on frames whose size differs from the first. `fps` gets the video's rate (or 25).
Status read_frames(const std::string& input, int max_frames, std::vector<cv::Mat>* frames, double* fps,
                   std::string* frame_dir);

}  // namespace physface
