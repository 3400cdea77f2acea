#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "physface/io/image_io.h"

namespace physface {
namespace {
namespace fs = std::filesystem;

Image gradient(int w, int h) {
  Image image;
  image.width = w;
  image.height = h;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      image.rgb.insert(image.rgb.end(), {static_cast<std::uint8_t>(x * 255 / std::max(1, w - 1)),
                                         static_cast<std::uint8_t>(y * 255 / std::max(1, h - 1)), 40});
  return image;
}

// a fresh directory per test under the system temp dir
class ImageIo : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("physface_image_io_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(ImageIo, PngRoundTripKeepsPixelsAndLeavesNoTemporaryFile) {
  const Image image = gradient(37, 20);  // odd width: rows are not 4-byte aligned
  const std::string path = (dir_ / "frame.png").string();
  ASSERT_TRUE(write_png(path, image).ok);
  Image back;
  const Status status = read_png(path, &back);
  ASSERT_TRUE(status.ok) << status.message;
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 20);
  EXPECT_EQ(back.rgb, image.rgb);  // also checks R and B are not swapped
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1);
  // overwriting replaces the file
  ASSERT_TRUE(write_png(path, gradient(5, 6)).ok);
  ASSERT_TRUE(read_png(path, &back).ok);
  EXPECT_EQ(back.width, 5);
}

TEST_F(ImageIo, WritingIntoAMissingDirectoryFailsNamingThePath) {
  const std::string path = (dir_ / "missing" / "frame.png").string();
  const Status status = write_png(path, gradient(8, 8));
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find(path), std::string::npos) << status.message;
  EXPECT_NE(status.message.find("does not exist"), std::string::npos) << status.message;
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(dir_ / "missing"));
}

TEST_F(ImageIo, WritingUnderAFileOrAnEmptyImageFails) {
  const fs::path file = dir_ / "plain.txt";
  std::ofstream(file) << "x";
  Status status = write_png((file / "frame.png").string(), gradient(8, 8));
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("not a directory"), std::string::npos) << status.message;

  status = write_png((dir_ / "empty.png").string(), Image{});
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("empty"), std::string::npos);
  Image broken = gradient(8, 8);
  broken.rgb.pop_back();
  EXPECT_FALSE(write_png((dir_ / "broken.png").string(), broken).ok);
  EXPECT_FALSE(fs::exists(dir_ / "empty.png"));
  EXPECT_FALSE(fs::exists(dir_ / "broken.png"));
}

TEST_F(ImageIo, ReadingAMissingOrCorruptFileFails) {
  Image image;
  Status status = read_png((dir_ / "nope.png").string(), &image);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("nope.png"), std::string::npos);
  std::ofstream(dir_ / "junk.png") << "not a png";
  EXPECT_FALSE(read_png((dir_ / "junk.png").string(), &image).ok);
}

TEST(Psnr, IdenticalImagesAreInfiniteAndDifferentOnesFinite) {
  const Image a = gradient(32, 32);
  EXPECT_TRUE(std::isinf(psnr(a, a)));
  Image b = a;
  b.rgb[10] = static_cast<std::uint8_t>(b.rgb[10] ^ 0x40);
  const double small_change = psnr(a, b);
  EXPECT_TRUE(std::isfinite(small_change));
  EXPECT_GT(small_change, 40.0);
  Image c = a;
  for (auto& v : c.rgb) v = static_cast<std::uint8_t>(255 - v);
  EXPECT_LT(psnr(a, c), small_change);
  EXPECT_EQ(psnr(a, gradient(16, 32)), 0.0);
}

TEST_F(ImageIo, VideoSinkWritesMp4OrFallsBackToPngFrames) {
  const Image frame = gradient(64, 48);
  Status status;
  auto sink = VideoSink::open((dir_ / "clip.mp4").string(), 25, 64, 48, &status);
  ASSERT_NE(sink, nullptr) << status.message;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(sink->write(frame).ok);
  EXPECT_FALSE(sink->write(gradient(10, 10)).ok);  // wrong size
  EXPECT_EQ(sink->frames_written(), 5);
  ASSERT_TRUE(sink->close().ok);
  EXPECT_FALSE(sink->write(frame).ok);
  if (sink->kind() == VideoSink::Kind::video) {
    EXPECT_GT(fs::file_size(dir_ / "clip.mp4"), 0u);
  } else {
    EXPECT_TRUE(fs::exists(dir_ / "clip_frames" / "frame_000004.png")) << sink->description();
  }

  // a codec that cannot open: numbered PNG frames, and the description says why
  auto fallback = VideoSink::open((dir_ / "bad.avi").string(), 25, 64, 48, &status, "ZZZZ");
  ASSERT_NE(fallback, nullptr) << status.message;
  EXPECT_EQ(fallback->kind(), VideoSink::Kind::png_frames);
  EXPECT_NE(fallback->description().find("no video codec"), std::string::npos) << fallback->description();
  ASSERT_TRUE(fallback->write(frame).ok);
  ASSERT_TRUE(fallback->write(frame).ok);
  EXPECT_TRUE(fs::exists(dir_ / "bad_frames" / "frame_000001.png"));
  EXPECT_FALSE(fs::exists(dir_ / "bad.avi"));
}

TEST_F(ImageIo, VideoSinkRejectsBadArguments) {
  Status status;
  EXPECT_EQ(VideoSink::open((dir_ / "a.mp4").string(), 0, 64, 48, &status), nullptr);
  EXPECT_NE(status.message.find("fps"), std::string::npos);
  EXPECT_EQ(VideoSink::open((dir_ / "a.mp4").string(), 25, 0, 48, &status), nullptr);
  EXPECT_EQ(VideoSink::open((dir_ / "nodir" / "a.mp4").string(), 25, 64, 48, &status), nullptr);
  EXPECT_NE(status.message.find("does not exist"), std::string::npos) << status.message;
}

}  // namespace
}  // namespace physface
