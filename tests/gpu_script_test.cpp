// benchmarks/gpu.sh as a GPU machine will run it, on lavapipe: labbra_bench packed with the shared
// libraries ldd names, then run from the pack, once with the host's libraries (the first set that
// loads) and once on the carried glibc and dynamic loader (the fallback for a host with an older
// glibc), with validation and synchronization validation (labbra_bench --validate exits 3 on any
// message) and a small mesh cap. The results hold the keys benchmarks/README.md documents, and the
// sparse kernels are bit-exact with the CPU reference.
#include <filesystem>
#include <set>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_support.h"

namespace fs = std::filesystem;
using labbra::test::slurp;
using labbra::test::testDir;

namespace {

struct ScriptRun {
    int code = -1;
    std::string output;  // stdout and stderr together
};

ScriptRun runScript(const fs::path& dir, const std::string& env, const std::string& args) {
    const fs::path log = dir / "script-output.txt";
    const std::string cmd = "cd '" + std::string(LABBRA_SOURCE_DIR) + "' && " + env + " bash '" +
                            std::string(LABBRA_SOURCE_DIR) + "/benchmarks/gpu.sh' " + args + " >'" + log.string() +
                            "' 2>&1";
    const int status = std::system(cmd.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(log)};
}

// The one file in `dir` whose name ends in `suffix`.
fs::path onlyFile(const fs::path& dir, const std::string& suffix) {
    fs::path found;
    int count = 0;
    for (const auto& e : fs::directory_iterator(dir)) {
        const std::string name = e.path().filename().string();
        if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
            found = e.path();
            ++count;
        }
    }
    EXPECT_EQ(count, 1) << "files ending in " << suffix << " in " << dir;
    return found;
}

// Lavapipe only, as every Vulkan test: the bit-exactness is defined there.
const std::string kLavapipe =
    "VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json VK_ICD_FILENAMES= LABBRA_GPU_DEVICE=llvmpipe";

void expectResultsShape(const nlohmann::json& j, const std::set<std::string>& kernels, size_t sizes) {
    ASSERT_TRUE(j.is_object());
    const std::set<std::string> topKeys = {"device", "triad_gbps", "cases", "end_to_end"};
    std::set<std::string> keys;
    for (const auto& [k, v] : j.items()) keys.insert(k);
    EXPECT_EQ(keys, topKeys);
    ASSERT_TRUE(j["device"].is_string());
    EXPECT_NE(j["device"].get<std::string>().find("llvmpipe"), std::string::npos) << j["device"];
    ASSERT_TRUE(j["triad_gbps"].is_number());
    EXPECT_GT(j["triad_gbps"].get<double>(), 0.1);
    ASSERT_TRUE(j["end_to_end"].is_array());
    ASSERT_TRUE(j["cases"].is_array());
    EXPECT_EQ(j["cases"].size(), kernels.size() * sizes);
    const std::set<std::string> caseKeys = {"kernel", "vertices", "ms", "gbps", "triad_fraction", "bit_exact"};
    std::set<std::string> seen;
    std::set<uint64_t> vertexCounts;
    for (const auto& c : j["cases"]) {
        std::set<std::string> ck;
        for (const auto& [k, v] : c.items()) ck.insert(k);
        EXPECT_EQ(ck, caseKeys) << c;
        ASSERT_TRUE(c["kernel"].is_string() && c["vertices"].is_number_unsigned() && c["ms"].is_number() &&
                    c["gbps"].is_number() && c["triad_fraction"].is_number() && c["bit_exact"].is_boolean())
            << c;
        const std::string kernel = c["kernel"];
        seen.insert(kernel);
        vertexCounts.insert(c["vertices"].get<uint64_t>());
        EXPECT_GT(c["ms"].get<double>(), 0.0) << c;
        EXPECT_GT(c["gbps"].get<double>(), 0.0) << c;
        EXPECT_NEAR(c["triad_fraction"].get<double>(), c["gbps"].get<double>() / j["triad_gbps"].get<double>(), 1e-9);
        // The sparse kernels are the CPU reference's arithmetic: bit for bit, on lavapipe.
        if (kernel.rfind("sparse-", 0) == 0) {
            EXPECT_TRUE(c["bit_exact"].get<bool>()) << c;
        }
    }
    EXPECT_EQ(seen, kernels);
    EXPECT_EQ(vertexCounts.size(), sizes);
}

}  // namespace

TEST(GpuScript, PacksAndRunsOnLavapipeWithValidation) {
    const fs::path dir = testDir("gpu_script", true);
    const fs::path pack = dir / "pack";
    const ScriptRun packed =
        runScript(dir, "LABBRA_BENCH='" + std::string(LABBRA_BENCH) + "'", "pack '" + pack.string() + "'");
    ASSERT_EQ(packed.code, 0) << packed.output;
    uintmax_t bytes = 0;
    for (const auto& e : fs::recursive_directory_iterator(pack))
        if (e.is_regular_file()) bytes += e.file_size();
    EXPECT_LE(bytes, uintmax_t(64) << 20) << "a carried folder holds at most 64 MiB";
    EXPECT_TRUE(fs::exists(pack / "bin/labbra_bench"));
    EXPECT_TRUE(fs::exists(pack / "glibc/ld-linux-x86-64.so.2"));
    EXPECT_TRUE(fs::exists(pack / "MANIFEST"));

    // Every kernel on the two smallest meshes (whatever the default head's size), with the host's
    // libraries.
    const fs::path out = dir / "out";
    fs::create_directories(out);
    const ScriptRun run =
        runScript(dir, kLavapipe + " OUT='" + out.string() + "'",
                  "run '" + pack.string() + "' -- --validate --max-level 1 --runs 3 --gpu-triad-mib 16");
    ASSERT_EQ(run.code, 0) << run.output;
    EXPECT_NE(run.output.find("libraries: host"), std::string::npos) << run.output;
    EXPECT_NE(run.output.find("== device: Vulkan: llvmpipe"), std::string::npos) << run.output;
    const nlohmann::json j = nlohmann::json::parse(slurp(onlyFile(out, ".json")));
    expectResultsShape(j, {"sparse-cpu-1", "sparse-cpu-n", "sparse-vulkan", "dense-cpu-n", "dense-vulkan"}, 2);
    const std::string md = slurp(onlyFile(out, ".md"));
    EXPECT_NE(md.find("validation: 0 messages"), std::string::npos) << md;
    EXPECT_NE(md.find("GPU timestamps"), std::string::npos);
    EXPECT_NE(md.find("## Render throughput"), std::string::npos);
    EXPECT_NE(md.find("Vulkan triad"), std::string::npos);
    EXPECT_NE(slurp(onlyFile(out, ".log")).find("sparse-vulkan"), std::string::npos);

    // One case, on the carried glibc and dynamic loader.
    const fs::path carriedOut = dir / "out-carried";
    fs::create_directories(carriedOut);
    const ScriptRun carried =
        runScript(dir, kLavapipe + " LABBRA_GPU_LIBS=carried OUT='" + carriedOut.string() + "'",
                  "run '" + pack.string() + "' -- --validate --kernel sparse-vulkan --vertices 15000 --runs 3");
    ASSERT_EQ(carried.code, 0) << carried.output;
    EXPECT_NE(carried.output.find("libraries: carried"), std::string::npos) << carried.output;
    const nlohmann::json one = nlohmann::json::parse(slurp(onlyFile(carriedOut, ".json")));
    expectResultsShape(one, {"sparse-vulkan"}, 1);
    EXPECT_NE(slurp(onlyFile(carriedOut, ".md")).find("validation: 0 messages"), std::string::npos);
}
