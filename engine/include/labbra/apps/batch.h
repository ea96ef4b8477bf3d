// Batch rendering of audiovisual corpora: a JSONL manifest of utterances becomes one folder per
// item (MP4, WAV, FAP stream, articulatory tracks, TextGrid, metadata with checksums), rendered by
// K workers that each keep one Festival process and one Vulkan device, resumable after a kill,
// and shardable across machines (or a Slurm job array) with no coordination. The operation behind
// `labbra batch`.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "labbra/interop/face_source.h"
#include "labbra/util/result.h"

namespace labbra {

// ---- The manifest: one JSON object per line ----
//   {"id": "s001", "text": "Ciao, come stai?", "voice": "lp"}
//   {"id": "s002", "fap": "anims/greeting.fap", "wav": "anims/greeting.wav"}
//   {"id": "s003", "wav": "rec/003.wav", "alignment": "rec/003.TextGrid"}
// with optional "view" (front, profile, three-quarter, both), "size" ("WxH" or [W, H]), "fps",
// "model" (rbf, cohen-massaro) and "seed". Relative paths are relative to the manifest's folder.
// Blank lines are skipped.
struct BatchItem {
    int line = 0;      // 1-based line in the manifest
    std::string id;    // [A-Za-z0-9._-], 1-128 characters, unique; names the item's folder
    std::string text;  // UTF-8 text for Festival...
    std::string voice = "pc";
    std::string fapPath;  // ...or an MPEG-4 .fap stream (optionally with wavPath)...
    std::string wavPath;  // ...or a recording with alignmentPath, or with `text` (its transcript, aligned)
    std::string alignmentPath;
    std::string view = "front";
    int width = 512, height = 512;
    double fps = 25.0;
    std::string model = "rbf";
    uint32_t seed = 1;
    // Optional: a glTF head and its description ("face": ["head.glb", "head.face.json"]), instead
    // of the default head.
    std::string gltfFacePath, faceDescriptionPath;
    // Optional: another of the default head's speakers ("identity": SEED, or "identity_coeffs":
    // "speaker.json"; docs/default_head.md, "Speakers"). Not with "face".
    std::optional<uint64_t> identitySeed;
    std::string identityCoefficientsPath;
    // Optional: "drive": "arkit" moves the lips through the head's own blendshapes (say --drive
    // arkit; a .fap item retargeted as render --drive arkit) and writes ID.weights.json beside.
    std::string drive = "faps";
    // The face the item asks for, as every command names one.
    FaceSource faceSource() const;
    std::string canonicalJson() const;  // the item as the metadata records it (sorted keys, resolved paths)
};

struct ManifestProblem {
    int line = 0;
    std::string id;       // when the line had one
    std::string message;  // "manifest.jsonl:3: unknown key 'vioce'"
};

struct Manifest {
    std::vector<BatchItem> items;
    std::vector<ManifestProblem> problems;  // bad lines: reported, the other items still run
};

// Parses a JSONL manifest. Each bad line (not JSON, not an object, unknown key, wrong type, no or
// duplicate id, no or conflicting input, out-of-range option) becomes a problem naming the source
// and the line; the others become items. Never fails as a whole.
Manifest parseManifest(std::string_view jsonl, std::string_view sourceName, const std::string& baseDirectory);

// Shard i of n (1-based) takes the items whose id hashes (FNV-1a 64) to i - 1 modulo n: a split
// that depends only on the ids, so the shards of any n partition the manifest.
bool inShard(std::string_view id, int shardIndex, int shardCount);

// ---- Running a batch ----

struct BatchProgress {
    int done = 0, failed = 0, skipped = 0, total = 0;  // total: the shard's valid items
    double elapsedS = 0;
    double itemsPerS = 0;  // of the items rendered in this run
};

struct BatchOptions {
    std::string manifestPath;
    std::string outputDir;
    int jobs = 1;  // workers, each with its own Festival process and Vulkan device
    int shardIndex = 1, shardCount = 1;
    bool validation = false;  // Vulkan validation + synchronization validation
    std::string festivalPath = "festival";
    std::string ffmpegPath = "ffmpeg";
    int encoderThreads = 2;                                // fixed, so the MP4s are the same bytes on every machine
    std::function<void(const BatchProgress&)> onProgress;  // from the workers, serialised
    bool isValid(std::string* why) const;
};

struct BatchSummary {
    int manifestLines = 0;
    int items = 0;     // in this shard
    int rendered = 0;  // completed by this run
    int skipped = 0;   // already complete (verified against their metadata and checksums)
    int failed = 0;    // items that failed plus the manifest's bad lines (in failures.jsonl)
    double wallS = 0;
    double audioS = 0;  // seconds of speech rendered by this run
    std::vector<ManifestProblem> failures;
    std::string indexPath, failuresPath;
    int shardIndex = 1, shardCount = 1;
    std::string briefReport() const;  // the counts and the files written
};

// Renders the shard's items into outputDir/<id>/: <id>.mp4, <id>.wav, <id>.fap, <id>.tracks.csv
// and <id>.TextGrid (the last two for text and recordings), every file written atomically, and
// <id>.json last (inputs, options, durations, labbra version, sizes and SHA-256 of every file). An
// item whose metadata verifies is skipped; any other is rendered again from scratch. Then
// outputDir/failures.jsonl (this run's failures) and outputDir/index.jsonl (every complete item of
// the manifest, whichever shard made it) are written. Errors: the manifest cannot be read, the
// output directory cannot be made, no worker could start.
Result<BatchSummary> runBatch(const BatchOptions& options);

// ---- Slurm ----

struct SlurmOptions {
    std::string manifestPath, outputDir;  // made absolute in the script
    int shards = 4;                       // array tasks 1..shards, task i runs --shard i/shards
    std::string partition;                // optional #SBATCH lines
    std::string time;                     // e.g. "02:00:00"
    std::string memory;                   // e.g. "8G"
    int cpusPerTask = 2;                  // also the workers per task (--jobs)
    std::string jobName = "labbra-batch";
    std::string labbraPath;  // the labbra executable (made absolute)
    bool isValid(std::string* why) const;
};
// An sbatch script for a job array running one shard per task.
Result<std::string> slurmScript(const SlurmOptions& options);
// `labbra batch --slurm-script`: the script, once the manifest is known to exist; makes the output
// directory, since Slurm opens each task's log there before the task runs.
Result<std::string> prepareSlurmBatch(const SlurmOptions& options);

}  // namespace labbra
