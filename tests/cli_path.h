// Where the built `facestation` executable is, for tests that run it: beside the test binaries in the
// build tree (build/tests/<module>/x -> build/ui/facestation). Found at run time rather than compiled
// in, so that test objects do not depend on the checkout's path and ccache can share them across clones.
#pragma once

#include <filesystem>
#include <string>

inline const char* facestation_test_cli_path() {
    static const std::string path = [] {
        std::error_code ec;
        const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
        return (exe.parent_path().parent_path().parent_path() / "ui" / "facestation").string();
    }();
    return path.c_str();
}
