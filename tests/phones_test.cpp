// The Italian phone set: every Festival phone, its SAMPA and IPA spellings, and its target row.
#include <gtest/gtest.h>

#include <string>

#include "labbra/speech/articulation.h"
#include "labbra/speech/speech.h"
#include "speech_support.h"

namespace {

using labbra::test::table;

TEST(Phones, EveryFestivalPhoneAndItsSampaAndIpaSpellings) {
    EXPECT_EQ(labbra::italianPhones().size(), 41u);
    for (const labbra::PhoneInfo& p : labbra::italianPhones()) {
        auto c = labbra::canonicalPhone(p.festival);
        ASSERT_TRUE(c) << p.festival;
        EXPECT_EQ(c->info, &p);
        if (p.phoneClass != labbra::PhoneClass::Pause) {
            EXPECT_NE(labbra::findTarget(table(), p.target), nullptr)
                << p.festival << " has no target row " << p.target;
        }
    }
    auto name = [](const char* n) {
        auto c = labbra::canonicalPhone(n);
        return c ? std::string(c->info->festival) : std::string("?");
    };
    EXPECT_EQ(name("ɛ"), "E");
    EXPECT_EQ(name("ˈɛ"), "E1");
    EXPECT_EQ(name("\"E"), "E1");
    EXPECT_EQ(name("ˈa"), "a1");
    EXPECT_EQ(name("t͡ʃ"), "tS");
    EXPECT_EQ(name("tʃ"), "tS");
    EXPECT_EQ(name("t_S"), "tS");
    EXPECT_EQ(name("dʒ"), "dZ");
    EXPECT_EQ(name("ɲ"), "J");
    EXPECT_EQ(name("ʎ"), "L");
    EXPECT_EQ(name("ŋ"), "ng");
    EXPECT_EQ(name("ɱ"), "nf");
    EXPECT_EQ(name("ɡ"), "g");
    EXPECT_EQ(name("ɾ"), "r");
    for (const char* pause : {"#", "_", "sil", "sp", "pau", "<p:>", ""}) EXPECT_EQ(name(pause), "#") << pause;
    auto longP = labbra::canonicalPhone("pː");
    ASSERT_TRUE(longP);
    EXPECT_TRUE(longP->long_);
    EXPECT_EQ(longP->info->festival, "p");
    for (const char* bad : {"x", "θ", "ˈp", "aa", "1"}) EXPECT_FALSE(labbra::canonicalPhone(bad)) << bad;
}

}  // namespace
