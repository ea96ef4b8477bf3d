// WAV audio: 16-bit PCM written and read back, and what cannot be read.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "labbra/speech/speech.h"

namespace {

TEST(Wav, RoundTripsAndRejectsWhatItCannotRead) {
    labbra::Audio a;
    a.sampleRate = 16000;
    for (int i = 0; i < 1000; ++i) a.samples.push_back(static_cast<int16_t>(i * 37 - 16000));
    auto back = labbra::parseWav(labbra::wavBytes(a), "a.wav");
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(back->samples, a.samples);
    EXPECT_EQ(back->sampleRate, 16000);
    EXPECT_NEAR(back->durationS(), 1000.0 / 16000.0, 1e-12);
    EXPECT_NE(labbra::parseWav("not a wav", "b.wav").error().message.find("b.wav: not a RIFF/WAVE file"),
              std::string::npos);
    std::string eightBit = labbra::wavBytes(a);
    eightBit[34] = 8;  // bits per sample
    EXPECT_NE(labbra::parseWav(eightBit, "c.wav").error().message.find("only 16-bit PCM"), std::string::npos);
}

}  // namespace
