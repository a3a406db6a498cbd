"""The ``hf`` source: DINOv2 and T5 loaded with transformers from local folders (random, tiny
configs written by the test; nothing is downloaded). The T5 encoder stays frozen."""

from __future__ import annotations

import numpy as np
import pytest
import tokenizers
import torch
import torch.nn.functional as F
import transformers
from vabench.adapters.dinov2_predictor import (
    DinoV2Predictor,
    PredictorConfig,
    TrainConfig,
    load_checkpoint,
    save_checkpoint,
)
from vabench.adapters.dinov2_predictor._data import images_tensor, targets  # noqa: E402
from vabench.adapters.dinov2_predictor.evaluate import predict_unit  # noqa: E402
from vabench.adapters.dinov2_predictor.training import make_optimizer  # noqa: E402

WORDS = ["<pad>", "</s>", "<unk>", "move", "the", "red", "blue", "green", "block", "to", "goal"]


@pytest.fixture(scope="module")
def hf_folders(tmp_path_factory):
    base = tmp_path_factory.mktemp("hf")
    torch.manual_seed(0)
    vision = transformers.Dinov2Model(
        transformers.Dinov2Config(
            hidden_size=32, num_hidden_layers=1, num_attention_heads=2, intermediate_size=64,
            image_size=32, patch_size=8,
        )
    )
    vision.save_pretrained(base / "dinov2")
    text = transformers.T5EncoderModel(
        transformers.T5Config(
            vocab_size=len(WORDS), d_model=24, d_kv=12, d_ff=48, num_layers=1, num_heads=2,
            pad_token_id=0, eos_token_id=1,
        )
    )
    text.save_pretrained(base / "t5")
    tok = tokenizers.Tokenizer(tokenizers.models.WordLevel({w: i for i, w in enumerate(WORDS)}, unk_token="<unk>"))
    tok.pre_tokenizer = tokenizers.pre_tokenizers.Whitespace()
    fast = transformers.PreTrainedTokenizerFast(tokenizer_object=tok, pad_token="<pad>", unk_token="<unk>", eos_token="</s>")
    fast.save_pretrained(base / "t5")
    return str(base / "dinov2"), str(base / "t5")


@pytest.fixture
def hf_config(hf_folders):
    vision, text = hf_folders
    return PredictorConfig(
        source="hf", vision_path=vision, text_path=text, image_size=(32, 32), dim=32, heads=2,
        fusion_layers=1, max_text_len=8,
    )


def test_hf_encoders_load_and_shapes(hf_config, trace_samples):
    model = DinoV2Predictor(hf_config).eval()
    assert type(model.vision.model).__name__ == "Dinov2Model"
    assert type(model.text.model).__name__ == "T5EncoderModel"
    ids, mask = model.tokenize([s.instruction for s in trace_samples[:3]])
    assert ids.shape == (3, 8) and mask[0].sum() == 7  # "move the red block to the goal"
    out, ground = model.forward_all(images_tensor(trace_samples[:3], (32, 32)), ids, mask)
    assert out.shape == (3, 8, 2)
    assert model.vision.offset == 1 and ground.shape == (3, 2, 16)  # the CLS token is skipped


def test_hf_text_encoder_is_frozen_through_training_steps(hf_config, trace_samples):
    torch.manual_seed(0)
    model = DinoV2Predictor(hf_config).train()
    assert hf_config.text_frozen and not model.text.model.training
    assert not any(p.requires_grad for p in model.text.parameters())
    text_before = {k: v.clone() for k, v in model.text.state_dict().items()}
    vision_before = {k: v.clone() for k, v in model.vision.state_dict().items()}
    opt = make_optimizer(model, TrainConfig(lr=1e-2))
    batch = trace_samples[:4]
    ids, mask = model.tokenize([s.instruction for s in batch])
    goal = torch.tensor(np.stack([targets(s, "trace", 8) for s in batch]), dtype=torch.float32)
    for _ in range(2):
        loss = F.l1_loss(model(images_tensor(batch, (32, 32)), ids, mask), goal)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert all(torch.equal(v, text_before[k]) for k, v in model.text.state_dict().items())
    assert any(not torch.equal(v, vision_before[k]) for k, v in model.vision.state_dict().items())
    assert not model.text.model.training  # dropout of the frozen encoder stays off


def test_hf_checkpoint_round_trip_reloads_text_from_its_folder(tmp_path, hf_config, hf_folders, trace_samples):
    torch.manual_seed(2)
    model = DinoV2Predictor(hf_config).eval()
    torch.nn.init.normal_(model.head.weight, std=0.5)
    save_checkpoint(model, tmp_path)
    from safetensors.torch import load_file

    stored = load_file(str(tmp_path / "model.safetensors"))
    assert not any(k.startswith("text.model.") for k in stored)  # frozen T5 is not copied
    assert any(k.startswith("vision.model.") for k in stored)
    loaded = load_checkpoint(tmp_path, vision=hf_folders[0], text=hf_folders[1])
    assert (predict_unit(model, trace_samples[:4]) == predict_unit(loaded, trace_samples[:4])).all()
