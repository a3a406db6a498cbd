"""The in-process llava-hf backend on CPU, with a tiny random LLaVA saved to a temp folder."""

from __future__ import annotations

import asyncio

import pytest
from _helpers import sample
from vabench.adapters._llava_local import VICUNA_V1_SYSTEM, LlavaLocal, vicuna_v1_prompt
from vabench.adapters.fsd import FSDAdapter

from vabench.errors import UsageError  # noqa: E402

WORDS = ("USER: ASSISTANT: a chat between curious user and an artificial intelligence assistant. The gives helpful, "
         "detailed, polite answers to the user's questions. <box> </box> <point> </point> [[1, 2]] robot task").split()


@pytest.fixture(scope="module")
def tiny_checkpoint(tmp_path_factory):
    import torch
    from tokenizers import Tokenizer, models, pre_tokenizers
    from transformers import (
        CLIPImageProcessor,
        CLIPVisionConfig,
        LlamaConfig,
        LlavaConfig,
        LlavaForConditionalGeneration,
        LlavaProcessor,
        PreTrainedTokenizerFast,
    )

    vocab = {"<unk>": 0, "<s>": 1, "</s>": 2, "<pad>": 3, "<image>": 4}
    for w in WORDS:
        vocab.setdefault(w, len(vocab))
    tk = Tokenizer(models.WordLevel(vocab, unk_token="<unk>"))
    tk.pre_tokenizer = pre_tokenizers.WhitespaceSplit()
    tok = PreTrainedTokenizerFast(tokenizer_object=tk, unk_token="<unk>", bos_token="<s>", eos_token="</s>",
                                  pad_token="<pad>", extra_special_tokens={"image_token": "<image>"})
    ip = CLIPImageProcessor(size={"shortest_edge": 28}, crop_size={"height": 28, "width": 28})
    proc = LlavaProcessor(image_processor=ip, tokenizer=tok, patch_size=14, vision_feature_select_strategy="default",
                          image_token="<image>", num_additional_image_tokens=1)
    cfg = LlavaConfig(
        vision_config=CLIPVisionConfig(hidden_size=16, intermediate_size=32, num_hidden_layers=2, num_attention_heads=2,
                                       image_size=28, patch_size=14),
        text_config=LlamaConfig(hidden_size=16, intermediate_size=32, num_hidden_layers=2, num_attention_heads=2,
                                num_key_value_heads=2, vocab_size=len(vocab), max_position_embeddings=512),
        image_token_index=4, vision_feature_select_strategy="default", vision_feature_layer=-2,
    )
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("tiny-llava")
    LlavaForConditionalGeneration(cfg).save_pretrained(path)
    proc.save_pretrained(path)
    return path


def _predict(adapter, samples):
    async def go():
        try:
            return [await adapter.predict(s) for s in samples]
        finally:
            await adapter.aclose()

    return asyncio.run(go())


def test_vicuna_v1_template():
    p = vicuna_v1_prompt("Where?")
    assert p == f"{VICUNA_V1_SYSTEM} USER: <image>\nWhere? ASSISTANT:"


def test_fsd_in_process_generates_and_caches(tiny_checkpoint):
    adapter = FSDAdapter(checkpoint=str(tiny_checkpoint), max_tokens=6)
    assert isinstance(adapter.backend, LlavaLocal)
    s = sample(1, task="trace", width=60, height=40)
    messages = adapter.messages(s)
    prompt = adapter.backend.prompt_for(messages)
    assert prompt.startswith(VICUNA_V1_SYSTEM + " USER: <image>\nYou are currently a robot")
    assert prompt.endswith("<point>[[x1, y1], [x2, y2], ...]</point>. ASSISTANT:")
    first, second = _predict(adapter, [s, s])
    assert isinstance(first.text, str) and not first.cached and second.cached and second.text == first.text
    assert first.usage["prompt_tokens"] > 4 and 1 <= first.usage["completion_tokens"] <= 6
    assert adapter.usage_totals()["requests"] == 1 and adapter.usage_totals()["cached"] == 1
    again = FSDAdapter(checkpoint=str(tiny_checkpoint), max_tokens=6, cache=False)
    (third,) = _predict(again, [s])
    assert third.text == first.text and not third.cached  # greedy decoding is deterministic


def test_choice_and_box_models_share_the_backend(tiny_checkpoint):
    from vabench.adapters.asmv2 import ASMv2Adapter

    a = ASMv2Adapter(checkpoint=str(tiny_checkpoint), max_tokens=3, cache=False)
    (p,) = _predict(a, [sample(2, task="choice", choices=("yes", "no"))])
    assert isinstance(p.text, str) and p.usage["completion_tokens"] <= 3


def test_bad_checkpoint_folder_is_a_usage_error(tmp_path):
    with pytest.raises(UsageError, match="config.json"):
        FSDAdapter(checkpoint=str(tmp_path))
    with pytest.raises(UsageError, match="not both"):
        FSDAdapter(checkpoint=str(tmp_path), base_url="http://127.0.0.1:9/v1")
