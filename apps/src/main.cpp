// hcm: the Human-Collaborative Manipulation Function (RRI interface spec v1.0) command line.
// Every error ends the program with one line on stderr and exit code 2 (unless a command documents another
// code for it); no exception leaves main.
#include <exception>
#include <iostream>

#include "commands.hpp"

int main(int argc, char** argv) {
  try {
    CLI::App app{"hcm " HCM_VERSION
                 " — human-collaborative manipulation function (RRI HCM interface spec v1.0)"};
    app.set_version_flag("--version", std::string("hcm ") + HCM_VERSION);
    app.require_subcommand(1);

    hcm::apps::CommandRunner run;
    hcm::apps::AddValidateCommand(app, run);
    hcm::apps::AddDemoCommand(app, run);
    hcm::apps::AddServeCommand(app, run);
    hcm::apps::AddClientCommand(app, run);
    hcm::apps::AddDatagenCommand(app, run);
    hcm::apps::AddEvalCommand(app, run);
    hcm::apps::AddCellCommand(app, run);
    hcm::apps::AddDetectCommand(app, run);
    hcm::apps::AddViewCommand(app, run);

    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      std::cerr << "hcm: " << e.what() << " (hcm --help for usage)" << std::endl;
      return 2;  // usage errors: exit 2, like unreadable input
    }
    return run ? run() : 2;
  } catch (const std::exception& e) {
    std::cerr << "hcm: " << e.what() << std::endl;
    return 2;
  } catch (...) {
    std::cerr << "hcm: unexpected error" << std::endl;
    return 2;
  }
}
