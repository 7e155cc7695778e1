// Where the checkout is, for tests that run its scripts: read at run time from the build tree's
// CMakeCache.txt (build/tests/<module>/x -> build/CMakeCache.txt), not compiled in, so that test objects
// do not depend on the checkout's path and ccache shares them across clones.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

inline const char* facestation_test_source_dir() {
    static const std::string path = [] {
        std::error_code ec;
        const auto build = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path().parent_path().parent_path();
        std::ifstream cache(build / "CMakeCache.txt");
        const std::string key = "CMAKE_HOME_DIRECTORY:INTERNAL=";
        for (std::string line; std::getline(cache, line);)
            if (line.rfind(key, 0) == 0) return line.substr(key.size());
        return build.parent_path().string();
    }();
    return path.c_str();
}
