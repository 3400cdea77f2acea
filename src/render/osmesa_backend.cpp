// OSMesa backend: one context per renderer, drawing into a client-memory RGBA buffer that is
// reallocated only when the (supersampled) size changes. Colours are already lit, so GL only
// interpolates them (smooth shading) with a depth test; supersampled frames are box-filtered down.
#include <GL/osmesa.h>
#include <GL/gl.h>

#include <cstdio>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "render_internal.h"

namespace physface::render_internal {
namespace {

std::string to_hex(unsigned value) {
  char text[16];
  std::snprintf(text, sizeof(text), "%04x", value);
  return text;
}

class OsmesaBackend final : public Backend {
 public:
  explicit OsmesaBackend(OSMesaContext context) : context_(context) {}
  ~OsmesaBackend() override { OSMesaDestroyContext(context_); }

  // makes the context current on a small buffer and records the GL strings
  Status start() {
    if (!ensure_buffer(16, 16)) return Status::error("OSMesa: could not make the context current");
    const auto* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    const auto* version = reinterpret_cast<const char*>(glGetString(GL_VERSION));
    description_ = std::string("osmesa: ") + (renderer ? renderer : "unknown renderer") + ", OpenGL " +
                   (version ? version : "unknown version");
    return Status::success();
  }

  Status draw(const Frame& frame, const RenderOptions& options, Image* out) override {
    const int k = options.supersample;
    const int width = options.width * k, height = options.height * k;
    if (!ensure_buffer(width, height)) return Status::error("OSMesa: could not bind a " + std::to_string(width) +
                                                            "x" + std::to_string(height) + " buffer");
    set_up_frame(frame, options, width, height);
    draw_surfaces(frame, options);
    draw_lines(frame, options);
    glFinish();
    // read every pending error flag so the next frame starts clean
    GLenum first_error = GL_NO_ERROR;
    for (GLenum error = glGetError(); error != GL_NO_ERROR; error = glGetError())
      if (first_error == GL_NO_ERROR) first_error = error;
    if (first_error != GL_NO_ERROR)
      return Status::error("OSMesa: GL error 0x" + to_hex(first_error) + " while drawing");
    read_back(options, out);
    return Status::success();
  }

  std::string description() const override { return description_; }
  int framebuffer_allocations() const override { return allocations_; }

 private:
  bool ensure_buffer(int width, int height) {
    if (width != buffer_width_ || height != buffer_height_) {
      buffer_.assign(static_cast<std::size_t>(width) * height * 4, 0);
      buffer_width_ = width;
      buffer_height_ = height;
      ++allocations_;
      bound_ = false;
    }
    // another renderer in this thread may have taken the GL context
    if (!bound_ || OSMesaGetCurrentContext() != context_) {
      if (!OSMesaMakeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, width, height)) return false;
      bound_ = true;
    }
    return true;
  }

  void set_up_frame(const Frame& frame, const RenderOptions& options, int width, int height) {
    glViewport(0, 0, width, height);
    glClearColor(static_cast<float>(options.background.x()), static_cast<float>(options.background.y()),
                 static_cast<float>(options.background.z()), 1.0f);
    glClearDepth(1.0);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glMatrixMode(GL_PROJECTION);
    glLoadMatrixd(frame.projection.data());
    glMatrixMode(GL_MODELVIEW);
    glLoadMatrixd(frame.view.data());
    glDisable(GL_LIGHTING);  // colours are lit per vertex on the CPU
    glShadeModel(GL_SMOOTH);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_DITHER);    // keeps frames byte-identical
    glFrontFace(GL_CCW);
    glEnableClientState(GL_VERTEX_ARRAY);
  }

  void draw_surfaces(const Frame& frame, const RenderOptions& options) {
    // pull filled triangles back a little so the wireframe drawn on them wins the depth test
    if (options.wireframe_overlay) {
      glEnable(GL_POLYGON_OFFSET_FILL);
      glPolygonOffset(1.0f, 1.0f);
    }
    glEnableClientState(GL_COLOR_ARRAY);
    glEnable(GL_CULL_FACE);
    for (std::size_t b = 0; b < frame.n_batches; ++b) {
      const TriangleBatch& batch = frame.batches[b];
      if (batch.indices.empty()) continue;
      const auto count = static_cast<GLsizei>(batch.indices.size());
      glVertexPointer(3, GL_FLOAT, 0, batch.xyz.data());
      // two passes: outer side with the front colours, inner side with the back colours
      glCullFace(GL_BACK);
      glColorPointer(3, GL_FLOAT, 0, batch.front_rgb.data());
      glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT, batch.indices.data());
      glCullFace(GL_FRONT);
      glColorPointer(3, GL_FLOAT, 0, batch.back_rgb.data());
      glDrawElements(GL_TRIANGLES, count, GL_UNSIGNED_INT, batch.indices.data());
    }
    glDisable(GL_CULL_FACE);
    glDisableClientState(GL_COLOR_ARRAY);
    glDisable(GL_POLYGON_OFFSET_FILL);

    if (options.wireframe_overlay) {
      glPolygonMode(GL_FRONT_AND_BACK, GL_LINE);
      glDepthFunc(GL_LEQUAL);
      glLineWidth(static_cast<float>(options.supersample));
      glColor3d(options.wireframe_colour.x(), options.wireframe_colour.y(), options.wireframe_colour.z());
      for (std::size_t b = 0; b < frame.n_batches; ++b) {
        const TriangleBatch& batch = frame.batches[b];
        if (!batch.wireframe || batch.indices.empty()) continue;
        glVertexPointer(3, GL_FLOAT, 0, batch.xyz.data());
        glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(batch.indices.size()), GL_UNSIGNED_INT,
                       batch.indices.data());
      }
      glPolygonMode(GL_FRONT_AND_BACK, GL_FILL);
      glDepthFunc(GL_LESS);
    }
  }

  void draw_lines(const Frame& frame, const RenderOptions& options) {
    if (!frame.lines) return;
    // depth-tested sets first, then the ones drawn on top
    for (const bool on_top : {false, true}) {
      if (on_top) glDisable(GL_DEPTH_TEST);
      for (const LineSet& set : *frame.lines) {
        if (set.on_top != on_top || set.from.cols() == 0) continue;
        line_xyz_.clear();
        for (Eigen::Index i = 0; i < set.from.cols(); ++i)
          for (const Matrix3X* end : {&set.from, &set.to})
            for (int c = 0; c < 3; ++c) line_xyz_.push_back(static_cast<float>((*end)(c, i)));
        glLineWidth(set.width * static_cast<float>(options.supersample));
        glColor3d(set.colour.x(), set.colour.y(), set.colour.z());
        glVertexPointer(3, GL_FLOAT, 0, line_xyz_.data());
        glDrawArrays(GL_LINES, 0, static_cast<GLsizei>(line_xyz_.size() / 3));
      }
    }
    glEnable(GL_DEPTH_TEST);
  }

  // bottom-up RGBA at k x size -> box filter -> top-down RGB
  void read_back(const RenderOptions& options, Image* out) {
    const cv::Mat full(buffer_height_, buffer_width_, CV_8UC4, buffer_.data());
    const cv::Mat* source = &full;
    if (options.supersample > 1) {
      // INTER_AREA with an integer factor averages each k x k block
      cv::resize(full, reduced_, cv::Size(options.width, options.height), 0, 0, cv::INTER_AREA);
      source = &reduced_;
    }
    cv::cvtColor(*source, rgb_, cv::COLOR_RGBA2RGB);
    cv::Mat target(options.height, options.width, CV_8UC3, out->rgb.data());
    cv::flip(rgb_, target, 0);
  }

  OSMesaContext context_;
  std::vector<std::uint8_t> buffer_;
  int buffer_width_ = 0, buffer_height_ = 0;
  int allocations_ = 0;
  bool bound_ = false;
  std::string description_;
  cv::Mat reduced_, rgb_;
  std::vector<float> line_xyz_;
};

}  // namespace

std::unique_ptr<Backend> make_osmesa_backend(Status* status) {
  OSMesaContext context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, nullptr);
  if (!context) {
    *status = Status::error("OSMesa: could not create an RGBA context with a 24-bit depth buffer");
    return nullptr;
  }
  auto backend = std::make_unique<OsmesaBackend>(context);
  *status = backend->start();
  if (!*status) return nullptr;
  return backend;
}

}  // namespace physface::render_internal
