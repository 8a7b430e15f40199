// `cdpr view [--config FILE] [--lcm-url URL] [--bind ADDR] [--port N] [--allow-commands]`: the
// user's live view in a browser, a process of its own (never inside the real-time daemon). It
// listens to the daemon's LCM messages (view_model.hpp) and serves one built-in page
// (view_page.cpp: no file and no network fetch) with cpp-httplib:
//   GET  /                 the page
//   GET  /events           server-sent events: the snapshot JSON, 20 per second
//   GET  /api/snapshot     the same JSON once
//   GET  /image.jpg?seq=N  the JPEG of frame N (one of the last few CDPR_IMAGE messages)
//   POST /api/command/stop|estop|home   only with --allow-commands (else 403); the request must
//        carry the header X-CDPR-Command: 1, which a page of another origin cannot send without
//        a CORS preflight this server never grants.
// Prints the URL on one line once it listens; serves until SIGINT or SIGTERM (exit 0).
#include <arpa/inet.h>
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "command.hpp"
#include "cdpr/config/config.hpp"
#include "cdpr/io/command_client.hpp"
#include "cdpr/io/lcm_bus.hpp"
#include "cdpr/io/lcm_channels.hpp"
#include "view_model.hpp"
// After Eigen (through the headers above): httplib.h includes <resolv.h>, whose macro _res
// breaks Eigen's headers, which use it as a parameter name.
#include <httplib.h>

namespace cdpr::cli {

/// The page (view_page.cpp).
extern const char* const kViewPageHtml;

namespace {

struct ViewArgs {
  std::string config;
  std::string lcm_url;
  std::string bind = "127.0.0.1";
  int port = 8080;
  bool allow_commands = false;
};

bool is_ipv6(const std::string& a) {
  in6_addr v6{};
  return inet_pton(AF_INET6, a.c_str(), &v6) == 1;
}

void check_bind_address(const std::string& a) {
  in_addr v4{};
  if (inet_pton(AF_INET, a.c_str(), &v4) != 1 && !is_ipv6(a)) {
    throw UsageError("view --bind: '" + a + "' is not an IPv4 or IPv6 address");
  }
}

// --config, else config/default.yaml when present, else the built-in defaults (the rule of
// cdpr ctl): the view needs lcm.url and the fixed landmarks' world positions.
Config view_config(const ViewArgs& a) {
  if (!a.config.empty()) return load_config(a.config);
  if (std::filesystem::exists("config/default.yaml")) return load_config("config/default.yaml");
  return Config{};
}

template <class Msg, class F>
void subscribe(io::Bus& bus, const char* channel, ViewModel& model, F on_message) {
  auto r = bus.subscribe(channel, [&model, on_message](std::string_view, std::span<const std::uint8_t> data) {
    auto m = io::decode_message<Msg>(data);
    if (!m) {
      model.count_malformed();
      return;
    }
    on_message(std::move(*m));
  });
  if (!r) throw std::runtime_error("view: subscribe " + std::string(channel) + ": " + r.error().message);
}

void subscribe_all(io::Bus& bus, ViewModel& model) {
  subscribe<cdpr::state_t>(bus, io::kStateChannel, model, [&model](cdpr::state_t m) { model.on_state(m, monotonic_now_s()); });
  subscribe<cdpr::health_t>(bus, io::kHealthChannel, model, [&model](cdpr::health_t m) { model.on_health(m, monotonic_now_s()); });
  subscribe<cdpr::landmarks_t>(bus, io::kLandmarksChannel, model, [&model](cdpr::landmarks_t m) { model.on_landmarks(m); });
  subscribe<cdpr::calibration_t>(bus, io::kCalibrationChannel, model, [&model](cdpr::calibration_t m) { model.on_calibration(m); });
  subscribe<cdpr::image_t>(bus, io::kImageChannel, model, [&model](cdpr::image_t m) { model.on_image(std::move(m)); });
  subscribe<cdpr::command_t>(bus, io::kCommandChannel, model, [&model](cdpr::command_t m) { model.on_command(m); });
}

// One of the three commands the page offers, sent as `cdpr ctl NAME` would (its own bus: the
// HTTP thread is not the LCM thread); the first acknowledgement as JSON.
nlohmann::json send_command(const std::string& url, const std::string& name) {
  auto bus = io::open_lcm_bus(url);
  if (!bus) return {{"sent", false}, {"reason", bus.error().message}};
  auto client = io::CommandClient::create(**bus);
  if (!client) return {{"sent", false}, {"reason", client.error().message}};
  io::CommandWaitOptions opt;
  opt.ack_timeout_s = 2.0;
  auto r = (*client)->send(io::CommandRequest{name, {}, ""}, opt);
  if (!r) return {{"sent", false}, {"reason", r.error().message}};
  return {{"sent", true}, {"command", name}, {"outcome", io::to_string(r->outcome)}, {"accepted", r->accepted},
          {"reason", r->reason}};
}

void add_routes(httplib::Server& srv, const ViewModel& model, const ViewArgs& a, const std::string& url,
                const std::atomic<bool>& stopping) {
  srv.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(kViewPageHtml, "text/html; charset=utf-8");
  });
  srv.Get("/api/snapshot", [&model](const httplib::Request&, httplib::Response& res) {
    res.set_content(model.snapshot(monotonic_now_s(), 0).dump(), "application/json");
  });
  srv.Get("/image.jpg", [&model](const httplib::Request& req, httplib::Response& res) {
    std::int64_t seq = -1;
    try {
      seq = std::stoll(req.get_param_value("seq"));
    } catch (const std::exception&) {
      res.status = 400;
      return;
    }
    auto jpeg = model.jpeg(seq);
    if (!jpeg) {
      res.status = 404;  // already replaced by newer images: the page asks for the next one
      return;
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(std::string(jpeg->begin(), jpeg->end()), "image/jpeg");
  });
  srv.Get("/events", [&model, &stopping](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    auto since = std::make_shared<std::uint64_t>(0);
    res.set_chunked_content_provider("text/event-stream", [&model, &stopping, since](std::size_t, httplib::DataSink& sink) {
      if (stopping.load()) return false;
      const nlohmann::json j = model.snapshot(monotonic_now_s(), *since);
      *since = j["plot_end"].get<std::uint64_t>();
      const std::string event = "data: " + j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n\n";
      if (!sink.write(event.data(), event.size())) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // 20 updates a second
      return true;
    });
  });
  srv.Post(R"(/api/command/(stop|estop|home))", [allow = a.allow_commands, url](const httplib::Request& req, httplib::Response& res) {
    if (!allow) {
      res.status = 403;
      res.set_content(R"({"sent":false,"reason":"commands are off: start cdpr view with --allow-commands"})", "application/json");
      return;
    }
    if (req.get_header_value("X-CDPR-Command") != "1") {
      res.status = 403;
      res.set_content(R"({"sent":false,"reason":"missing header X-CDPR-Command: 1"})", "application/json");
      return;
    }
    res.set_content(send_command(url, req.matches[1]).dump(), "application/json");
  });
}

// Binds as asked; the port bound (the one picked for --port 0). Failure is one line, exit 1.
int bind_server(httplib::Server& srv, const ViewArgs& a) {
  errno = 0;
  int port = a.port;
  bool ok = true;
  if (a.port == 0) {
    port = srv.bind_to_any_port(a.bind);
    ok = port > 0;
  } else {
    ok = srv.bind_to_port(a.bind, a.port);
  }
  if (!ok) {
    const int e = errno;
    std::string m = "view: cannot listen on " + a.bind + ":" + std::to_string(a.port);
    if (e != 0) m += ": " + std::string(std::strerror(e));
    if (e == EADDRINUSE) m += " (another program serves this port: choose one with --port, or --port 0)";
    throw std::runtime_error(m);
  }
  return port;
}

void run_view(const ViewArgs& a) {
  check_bind_address(a.bind);
  const Config cfg = view_config(a);
  const std::string url = io::select_lcm_url(a.lcm_url, cfg.lcm.url);
  auto bus = io::open_lcm_bus(url);
  if (!bus) throw UsageError("view: LCM " + url + ": " + bus.error().message);
  ViewModel model(cfg.vision.fixed_landmarks, a.allow_commands);
  subscribe_all(**bus, model);

  httplib::Server srv;
  // httplib's default also sets SO_REUSEPORT, which lets a second view bind the same port and
  // share its connections; SO_REUSEADDR alone allows a quick restart and refuses a port in use.
  srv.set_socket_options([](socket_t sock) {
    const int yes = 1;
    (void)setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  std::atomic<bool> stopping{false};
  add_routes(srv, model, a, url, stopping);
  const int port = bind_server(srv, a);
  // SIGINT and SIGTERM are taken by sigwait() below, in every thread started from here on.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  const std::string host = is_ipv6(a.bind) ? "[" + a.bind + "]" : a.bind;
  std::cout << "http://" << host << ":" << port << "/\n" << std::flush;

  std::thread lcm([&] {
    while (!stopping.load()) (void)(*bus)->handle(0.1);
  });
  std::thread http([&srv] { srv.listen_after_bind(); });
  int sig = 0;
  sigwait(&sigs, &sig);
  stopping.store(true);
  srv.stop();
  http.join();
  lcm.join();
  pthread_sigmask(SIG_UNBLOCK, &sigs, nullptr);
}

}  // namespace

void add_view_command(CLI::App& app, Context& ctx) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd = app.add_subcommand("view", "Live view of the running daemon in a browser (camera image, overlay, plots, health)");
  cmd->add_option("--config", args->config, "config file (lcm.url, the fixed landmarks; default config/default.yaml if present)");
  cmd->add_option("--lcm-url", args->lcm_url, "LCM URL (default $LCM_DEFAULT_URL, else lcm.url)");
  cmd->add_option("--bind", args->bind, "address to listen on (loopback by default)")->capture_default_str();
  cmd->add_option("--port", args->port, "TCP port; 0 picks a free one")->check(CLI::Range(0, 65535))->capture_default_str();
  cmd->add_flag("--allow-commands", args->allow_commands, "let the page send stop, estop and home");
  cmd->callback([args, &ctx] {
    run_view(*args);
    ctx.exit_code = 0;
  });
}

}  // namespace cdpr::cli
