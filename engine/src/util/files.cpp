#include "labbra/util/files.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace labbra {

Status writeFileAtomically(const std::string& path, std::string_view bytes) {
    namespace fs = std::filesystem;
    if (path.empty()) return makeError("output path is empty");
    const fs::path target(path);
    std::error_code ec;
    if (fs::is_directory(target, ec)) return makeError(path + ": is a directory");
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    if (!fs::is_directory(dir, ec)) return makeError(path + ": directory " + dir.string() + " does not exist");
    std::string tmpl = (dir / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
    const int fd = mkstemp(tmpl.data());
    if (fd < 0) return makeError(path + ": cannot create a temporary file: " + std::strerror(errno));
    size_t written = 0;
    while (written < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
        if (n < 0) {
            if (errno == EINTR) continue;
            const std::string why = std::strerror(errno);
            ::close(fd);
            ::unlink(tmpl.c_str());
            return makeError(path + ": write failed: " + why);
        }
        written += static_cast<size_t>(n);
    }
    if (::fsync(fd) != 0 || ::close(fd) != 0) {
        const std::string why = std::strerror(errno);
        ::unlink(tmpl.c_str());
        return makeError(path + ": flush failed: " + why);
    }
    ::chmod(tmpl.c_str(), 0644);
    if (std::rename(tmpl.c_str(), path.c_str()) != 0) {
        const std::string why = std::strerror(errno);
        ::unlink(tmpl.c_str());
        return makeError(path + ": rename failed: " + why);
    }
    return {};
}

Result<std::string> readFile(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return makeError(path + ": cannot open: " + std::strerror(errno));
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) return makeError(path + ": read failed");
    return ss.str();
}

namespace {

namespace fs = std::filesystem;

// ".NAME.tmp-XXXXXX" (mkstemp's six characters) or ".NAME.tmp.EXT"; the name of the output it
// belongs to, or empty.
std::string_view outputOfTemporary(std::string_view file) {
    if (file.size() < 2 || file[0] != '.') return {};
    const size_t atomic = file.rfind(".tmp-");
    if (atomic != std::string_view::npos && atomic > 1 && file.size() == atomic + 5 + 6) {
        const std::string_view suffix = file.substr(atomic + 5);
        if (std::all_of(suffix.begin(), suffix.end(),
                        [](char c) { return std::isalnum(static_cast<unsigned char>(c)); }))
            return file.substr(1, atomic - 1);
    }
    const size_t produced = file.rfind(".tmp.");
    if (produced != std::string_view::npos && produced > 1 && file.find('/', produced) == std::string_view::npos &&
        file.size() > produced + 5)
        return file.substr(1, produced - 1);
    return {};
}

// Whether `file` is a temporary of `output`, or a temporary of one of its temporaries.
bool isTemporaryOf(std::string_view file, const std::function<bool(std::string_view)>& isOutput) {
    const std::string_view owner = outputOfTemporary(file);
    if (owner.empty()) return false;
    if (isOutput(owner)) return true;
    return isTemporaryOf(owner, isOutput);
}

int removeMatching(const fs::path& dir, const std::function<bool(std::string_view)>& isOutput,
                   const std::string& inUse = "") {
    std::error_code ec;
    int removed = 0;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string name = it->path().filename().string();
        if (!isTemporaryOf(name, isOutput) || !it->is_regular_file(ec)) continue;
        if (!inUse.empty() && fs::equivalent(it->path(), inUse, ec)) continue;
        std::error_code removeError;
        if (fs::remove(it->path(), removeError)) ++removed;
    }
    return removed;
}

}  // namespace

std::string temporaryPath(const std::string& output, std::string_view extension) {
    const fs::path target(output);
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    return (dir / ("." + target.filename().string() + ".tmp." + std::string(extension))).string();
}

int removeStaleTemporaries(const std::string& output, const std::string& inUse) {
    if (output.empty()) return 0;
    const fs::path target(output);
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    const std::string name = target.filename().string();
    if (name.empty()) return 0;
    return removeMatching(
        dir, [&](std::string_view owner) { return owner == name; }, inUse);
}

int removeStaleTemporariesIn(const std::string& directory, bool (*isOutput)(std::string_view name)) {
    return removeMatching(directory, [&](std::string_view owner) { return isOutput(owner); });
}

}  // namespace labbra
