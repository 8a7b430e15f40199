#include "cdpr/runtime/scan_worker.hpp"

#include <pthread.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "cdpr/control/controller.hpp"
#include "cdpr/core/atomic_file.hpp"
#include "cdpr/scan/plan.hpp"
#include "daemon_impl.hpp"

namespace cdpr::runtime {

namespace fs = std::filesystem;

namespace {

Result<std::string> read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail("cannot read " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The images of a folder that OpenCV reads, in name order.
std::vector<std::string> image_files(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (e.is_regular_file() && (ext == ".png" || ext == ".pgm" || ext == ".tif" || ext == ".tiff" || ext == ".jpg" ||
                                ext == ".jpeg" || ext == ".bmp")) {
      out.push_back(e.path().string());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

Result<ScanImage> read_gray(const std::string& path) {
  const cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty()) return fail("cannot read image " + path);
  ScanImage img;
  img.width = m.cols;
  img.height = m.rows;
  img.gray.resize(static_cast<std::size_t>(m.cols) * static_cast<std::size_t>(m.rows));
  for (int y = 0; y < m.rows; ++y) std::copy_n(m.ptr<std::uint8_t>(y), m.cols, img.gray.data() + static_cast<std::size_t>(y) * m.cols);
  return img;
}

// An output folder may be new or empty (like every command that writes a folder).
Result<void> check_out_dir(const fs::path& out) {
  std::error_code ec;
  if (!fs::exists(out, ec)) return {};
  if (!fs::is_directory(out, ec)) return fail(out.string() + " exists and is not a folder");
  if (!fs::is_empty(out, ec)) return fail(out.string() + " is not empty");
  return {};
}

}  // namespace

/// A scan in progress: its plan (the image names), where it goes, the rows written so far.
struct ScanWorker::Job {
  std::uint64_t id = 0;
  std::vector<scan::PlanEntry> plan;
  fs::path out;
  fs::path staging;
  std::vector<ScanRequest> rows;  ///< per written image
  std::vector<std::array<double, 3>> truth;  ///< per written image: capture sim's true offset, lateral, angle
};

Result<ScanCaptureFn> open_scan_capture(const std::string& capture) {
  if (capture.rfind("/dev/", 0) == 0) {
    // A V4L2 head camera: OpenCV's V4L2 back end, one frame per grab (the newest: a few frames
    // are read first so none from before the view's rest is taken).
    auto cam = std::make_shared<cv::VideoCapture>();
    return ScanCaptureFn([cam, capture](const ScanRequest&) -> Result<ScanImage> {
      if (!cam->isOpened() && !cam->open(capture, cv::CAP_V4L2)) return fail("scan.capture: cannot open " + capture);
      cv::Mat frame;
      for (int i = 0; i < 4; ++i) {
        if (!cam->read(frame) || frame.empty()) return fail("scan.capture: no frame from " + capture);
      }
      cv::Mat g;
      if (frame.channels() == 1) g = frame; else cv::cvtColor(frame, g, cv::COLOR_BGR2GRAY);
      ScanImage img;
      img.width = g.cols;
      img.height = g.rows;
      img.gray.assign(g.datastart, g.dataend);
      return img;
    });
  }
  std::error_code ec;
  if (!fs::is_directory(capture, ec)) return fail("scan.capture: " + capture + " is neither sim, a /dev/ device nor a folder");
  auto files = std::make_shared<std::vector<std::string>>(image_files(capture));
  if (files->empty()) return fail("scan.capture: no images in " + capture);
  auto next = std::make_shared<std::size_t>(0);
  return ScanCaptureFn([files, next, capture](const ScanRequest&) -> Result<ScanImage> {
    if (*next >= files->size()) return fail("scan.capture: the " + std::to_string(files->size()) + " images of " + capture + " are used up");
    return read_gray((*files)[(*next)++]);
  });
}

void load_scan_plan(control::ControllerCommand& cmd) {
  if (cmd.kind != control::CommandKind::scan) return;
  cmd.points.clear();
  cmd.points_error.clear();
  auto parts = control::split_scan_command_text(cmd.text);
  if (!parts) {
    cmd.points_error = parts.error().message;
    return;
  }
  auto text = read_text(parts->first);
  auto plan = text ? scan::parse_plan_csv(*text) : Result<std::vector<scan::PlanEntry>>(fail(text.error().message));
  if (!plan) {
    cmd.points_error = text ? parts->first + ": " + plan.error().message : plan.error().message;
    return;
  }
  if (plan->empty()) {
    cmd.points_error = parts->first + ": the plan has no rows";
    return;
  }
  if (auto c = check_out_dir(fs::path(parts->second)); !c) {
    cmd.points_error = "--out " + c.error().message;
    return;
  }
  for (const scan::PlanEntry& e : *plan) cmd.points.emplace_back(e.offset_mm, e.angle_deg);
}

ScanWorker::ScanWorker(ScanCaptureFn capture, bool threaded) : capture_(std::move(capture)), threaded_(threaded) {
  if (threaded_) thread_ = std::thread([this] { run(); });
}

ScanWorker::~ScanWorker() {
  if (thread_.joinable()) {
    stop_.store(true);
    posted_.fetch_add(1, std::memory_order_release);
    posted_.notify_one();
    thread_.join();
  }
  // A scan still open when the daemon ends leaves nothing behind.
  if (job_) {
    std::error_code ec;
    fs::remove_all(job_->staging, ec);
  }
}

bool ScanWorker::post(const ScanRequest& r) {
  if (!threaded_) return outcomes_.try_push(carry_out(r));
  if (!requests_.try_push(r)) return false;
  posted_.fetch_add(1, std::memory_order_release);
  posted_.notify_one();
  return true;
}

bool ScanWorker::collect(ScanOutcome& out) { return outcomes_.try_pop(out); }

void ScanWorker::run() {
  pthread_setname_np(pthread_self(), "cdpr-scan");
  // nice +10: a frame's grab, render (sim) or PNG encoding must not delay the link or the
  // simulated board (their silence is a fault) nor the frame path.
  lower_this_threads_priority();
  ScanRequest r;
  for (;;) {
    const std::uint32_t seen = posted_.load(std::memory_order_acquire);
    while (requests_.try_pop(r)) {
      ScanOutcome o = carry_out(r);
      // The control thread drains outcomes every tick; a full queue only waits for it.
      while (!outcomes_.try_push(std::move(o))) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    if (stop_.load()) return;
    posted_.wait(seen, std::memory_order_acquire);
  }
}

namespace {

// The scan's own record beside PLAN.csv: nominal and measured offsets, the angles.
// With capture sim also the truth of each view.
std::string scan_csv(const std::vector<scan::PlanEntry>& plan, const std::vector<ScanRequest>& rows,
                     const std::vector<std::array<double, 3>>& truth) {
  const bool sim = !truth.empty() && std::isfinite(truth.front()[0]);
  std::string s = "image,nominal_offset_mm,measured_offset_mm,offset_sigma_mm,lateral_mm,offset_frames,angle_deg,reported_angle_deg";
  s += sim ? ",true_offset_mm,true_lateral_mm,true_angle_deg\n" : "\n";
  char buf[256];
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const ScanRequest& r = rows[i];
    std::snprintf(buf, sizeof buf, ",%.4f,%.4f,%.4f,%.4f,%d,%.4f,%.4f", r.nominal_offset_mm, r.measured_offset_mm,
                  r.offset_sigma_mm, r.lateral_mm, r.offset_frames, r.angle_deg, r.reported_angle_deg);
    s += fs::path(plan[static_cast<std::size_t>(r.index)].image).filename().replace_extension(".png").string() + buf;
    if (sim) {
      std::snprintf(buf, sizeof buf, ",%.4f,%.4f,%.4f", truth[i][0], truth[i][1], truth[i][2]);
      s += buf;
    }
    s += "\n";
  }
  return s;
}


}  // namespace

Result<void> ScanWorker::begin_job(const ScanRequest& r) {
  std::error_code ec;
  if (job_) fs::remove_all(job_->staging, ec);
  job_.reset();
  auto parts = control::split_scan_command_text(r.text);
  if (!parts) return fail(parts.error().message);
  auto text = read_text(parts->first);
  if (!text) return fail(text.error().message);
  auto plan = scan::parse_plan_csv(*text);
  if (!plan) return fail(parts->first + ": " + plan.error().message);
  auto job = std::make_unique<Job>();
  job->id = r.job;
  job->plan = std::move(*plan);
  job->out = fs::path(parts->second).lexically_normal();
  if (job->out.filename().empty()) job->out = job->out.parent_path();
  if (auto c = check_out_dir(job->out); !c) return c;
  std::string hidden = ".";
  hidden.append(job->out.filename().string()).append(".partial");
  job->staging = job->out.parent_path() / hidden;
  fs::remove_all(job->staging, ec);
  if (!fs::create_directories(job->staging, ec) || ec) return fail("cannot create " + job->staging.string() + ": " + ec.message());
  job_ = std::move(job);
  return {};
}

Result<void> ScanWorker::commit_job(const ScanRequest& r) {
  if (!job_ || job_->id != r.job) return fail("scan worker: no scan open");
  std::vector<scan::PlanEntry> measured;
  for (const ScanRequest& row : job_->rows) {
    scan::PlanEntry e;
    e.image = fs::path(job_->plan[static_cast<std::size_t>(row.index)].image).filename().replace_extension(".png").string();
    e.offset_mm = row.measured_offset_mm;
    e.angle_deg = row.angle_deg;
    e.shift_x_mm = row.shift_x_mm;
    e.shift_y_mm = row.shift_y_mm;
    measured.push_back(std::move(e));
  }
  if (auto w = write_file_atomically((job_->staging / "PLAN.csv").string(), scan::format_plan_csv(measured)); !w) return w;
  if (auto w = write_file_atomically((job_->staging / "scan.csv").string(), scan_csv(job_->plan, job_->rows, job_->truth)); !w) {
    return w;
  }
  if (auto c = check_out_dir(job_->out); !c) return c;
  std::error_code ec;
  fs::remove(job_->out, ec);  // an empty folder given as the output
  fs::rename(job_->staging, job_->out, ec);
  if (ec) return fail("cannot rename " + job_->staging.string() + " to " + job_->out.string() + ": " + ec.message());
  job_.reset();
  return {};
}

ScanOutcome ScanWorker::carry_out(const ScanRequest& r) {
  ScanOutcome o;
  o.job = r.job;
  o.kind = r.kind;
  o.index = r.index;
  const auto failed = [&](std::string why) {
    o.ok = false;
    o.error = std::move(why);
    return o;
  };
  std::error_code ec;
  switch (r.kind) {
    case ScanRequest::Kind::begin:
      if (auto b = begin_job(r); !b) return failed(b.error().message);
      o.ok = true;
      return o;
    case ScanRequest::Kind::grab: {
      if (!job_ || job_->id != r.job) return failed("scan worker: no scan open");
      if (r.index < 0 || static_cast<std::size_t>(r.index) >= job_->plan.size()) return failed("scan worker: row out of the plan");
      auto img = capture_(r);
      if (!img) return failed(img.error().message);
      const cv::Mat m(img->height, img->width, CV_8UC1, img->gray.data());
      const std::string name = fs::path(job_->plan[static_cast<std::size_t>(r.index)].image).filename().string();
      const fs::path file = job_->staging / (fs::path(name).replace_extension(".png"));
      try {
        if (!cv::imwrite(file.string(), m)) return failed("cannot write " + file.string());
      } catch (const cv::Exception& e) {
        return failed("cannot write " + file.string() + ": " + e.what());
      }
      job_->rows.push_back(r);
      job_->truth.push_back({img->true_offset_mm, img->true_lateral_mm, img->true_angle_deg});
      o.ok = true;
      return o;
    }
    case ScanRequest::Kind::commit:
      if (auto c = commit_job(r); !c) return failed(c.error().message);
      o.ok = true;
      return o;
    case ScanRequest::Kind::abort:
      if (job_) fs::remove_all(job_->staging, ec);
      job_.reset();
      o.ok = true;
      return o;
  }
  return failed("scan worker: unknown request");
}

}  // namespace cdpr::runtime
