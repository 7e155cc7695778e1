// The `facestation` executable: every subcommand of the station behind one CLI11 app.
#include <CLI/CLI.hpp>
#include <cstdlib>

#include "facestation/ui/cli_support.h"

int main(int argc, char** argv) {
    // PCL's OpenMP loops (ICP, normals) otherwise spin their idle threads: on a 2-core station that
    // runs two processing workers, spinning threads steal the cores the workers need. Before any
    // OpenMP runtime starts; a value the user set wins.
    ::setenv("OMP_WAIT_POLICY", "PASSIVE", 0);
    CLI::App app{"FaceStation: 3D face capture, correspondence and animation"};
    app.require_subcommand(1);
    int exit_status = 0;
    facestation::ui::add_registered_commands(app, exit_status);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // --help prints usage and exits 0; usage errors get one line and status 2 (invalid_argument).
        if (e.get_exit_code() == 0) return app.exit(e);
        std::cerr << "facestation: invalid_argument: " << e.what() << " (see --help)" << std::endl;
        return 2;
    }
    return exit_status;
}
