// hcm: the Human-Collaborative Manipulation Function (RRI interface spec v1.0) command line.
#include <iostream>

#include "commands.hpp"

int main(int argc, char** argv) {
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

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;  // usage errors: exit 2, like unreadable input
  }
  return run ? run() : 2;
}
