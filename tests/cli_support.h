// Running the labbra tool from a test as a user would: in a directory, capturing stdout, stderr
// and the exit code.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace labbra::test {

struct CliRun {
    int code;
    std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

// A directory of its own for a test file's outputs, under the build tree (emptied first when asked).
inline std::filesystem::path testDir(const std::string& name, bool clean = false) {
    const std::filesystem::path d = std::filesystem::path(LABBRA_BINARY_DIR) / "test-output" / name;
    if (clean) std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    return d;
}

// `env` is prepended to the command line (e.g. "VAR=1 "); `args` may hold shell redirections.
inline CliRun runCli(const std::filesystem::path& dir, const std::string& args, const std::string& env = "") {
    const std::filesystem::path out = dir / "stdout.txt", err = dir / "stderr.txt";
    const std::string cmd = "cd '" + dir.string() + "' && " + env + "'" + LABBRA_CLI + "' " + args + " >'" +
                            out.string() + "' 2>'" + err.string() + "'";
    const int status = std::system(cmd.c_str());
    return {WEXITSTATUS(status), slurp(out), slurp(err)};
}

}  // namespace labbra::test
