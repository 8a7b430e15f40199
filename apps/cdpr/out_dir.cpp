#include "out_dir.hpp"

#include <fstream>
#include <system_error>

#include <unistd.h>

#include "command.hpp"

namespace cdpr::cli {

OutDir::OutDir(std::string final_dir) : final_(std::move(final_dir)) {
  std::error_code ec;
  if (std::filesystem::exists(final_, ec) && !std::filesystem::is_empty(final_, ec)) {
    throw UsageError(final_.string() + ": exists and is not empty (nothing written)");
  }
  const auto parent = final_.has_parent_path() ? final_.parent_path() : std::filesystem::path(".");
  partial_ = parent / ("." + final_.filename().string() + ".partial-" + std::to_string(::getpid()));
  std::filesystem::remove_all(partial_, ec);
  if (!std::filesystem::create_directories(partial_, ec)) {
    throw UsageError("cannot create " + partial_.string() + ": " + ec.message());
  }
}

OutDir::~OutDir() {
  if (done_) return;
  std::error_code ec;
  std::filesystem::remove_all(partial_, ec);
}

std::string OutDir::path(const std::string& name) const { return (partial_ / name).string(); }

void OutDir::write(const std::string& name, const std::string& bytes) const {
  const auto p = partial_ / name;
  std::error_code ec;
  std::filesystem::create_directories(p.parent_path(), ec);
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f.flush()) throw UsageError("cannot write " + final_.string() + "/" + name);
}

void OutDir::commit() {
  std::error_code ec;
  if (std::filesystem::exists(final_, ec)) std::filesystem::remove(final_, ec);  // empty: checked above
  std::filesystem::rename(partial_, final_, ec);
  if (ec) throw UsageError("cannot rename " + partial_.string() + " to " + final_.string() + ": " + ec.message());
  done_ = true;
}

}  // namespace cdpr::cli
