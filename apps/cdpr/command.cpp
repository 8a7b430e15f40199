// The shared plumbing of command.hpp (also linked into the tests that run a command in-process).
#include <algorithm>
#include <iostream>

#include "command.hpp"
#include "cdpr/core/yaml_reader.hpp"

namespace cdpr::cli {

// Invalid UTF-8 (a file name in another encoding) is replaced, not thrown: one odd name must not
// end a batch.
void print_json(const nlohmann::json& j) {
  std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n" << std::flush;
}

std::string one_line(std::string s) {
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return s;
}

int run_app(CLI::App& app, Context& ctx, std::vector<std::string> args) {
  std::reverse(args.begin(), args.end());  // CLI11 takes a vector last argument first
  try {
    app.parse(args);
  } catch (const CLI::CallForVersion& e) {
    std::cout << e.what() << "\n";
    return 0;
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "cdpr: " << e.what() << " (try --help)\n";
    return 2;
  } catch (const ConfigError& e) {
    std::cerr << "cdpr: " << e.what() << "\n";
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "cdpr: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "cdpr: " << one_line(e.what()) << "\n";
    return 1;
  }
  return ctx.exit_code;
}

}  // namespace cdpr::cli
