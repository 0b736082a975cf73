import pytest
import torch
from pixeldrive.models import MnihEncoder
from pixeldrive.models.encoders import bf16_supported


def test_bf16_encoder_matches_fp32_and_keeps_float32_outputs_and_grads():
    torch.manual_seed(0)
    fp32 = MnihEncoder(4, 64, width=0.5, features=32)
    bf16 = MnihEncoder(4, 64, width=0.5, features=32, precision="bf16")
    bf16.load_state_dict(fp32.state_dict())
    x = torch.randint(0, 256, (8, 4, 64, 64), dtype=torch.uint8)
    a, b = fp32(x), bf16(x)
    assert b.dtype == torch.float32
    assert torch.allclose(a, b, atol=0.05 * float(a.abs().max()) + 1e-3)
    b.sum().backward()
    assert all(p.grad is not None and p.grad.dtype == torch.float32 for p in bf16.parameters())


def test_unknown_precision_is_refused():
    with pytest.raises(ValueError, match="precision"):
        MnihEncoder(4, 64, precision="fp8")


def test_bf16_support_is_a_boolean_and_auto_resolves_to_a_known_precision():
    from pixeldrive.agents.base import resolve_precision

    assert isinstance(bf16_supported("cpu"), bool)
    assert resolve_precision("auto", "cpu") == ("bf16" if bf16_supported("cpu") else "fp32")
    assert resolve_precision("fp32", "cpu") == "fp32"


@pytest.mark.parametrize(
    ("caps", "native"),
    [
        ({"architecture": "x86_64", "avx512_f": True, "avx512_bf16": False, "amx_bf16": False},
         False),
        ({"architecture": "x86_64", "avx512_f": True, "avx512_bf16": True}, True),
        ({"architecture": "x86_64", "avx2": True, "amx_bf16": True}, True),
        ({"architecture": "x86_64", "avx2": True}, False),
        ({"architecture": "aarch64", "neon": True, "bf16": True}, True),
        ({"architecture": "aarch64", "neon": True, "bf16": False}, False),
    ],
)
def test_bf16_counts_as_native_only_with_the_bf16_instructions(monkeypatch, caps, native):
    # oneDNN says yes on any AVX-512 core, where bf16 runs emulated and slower than fp32
    from pixeldrive.agents.base import resolve_precision

    monkeypatch.setattr(torch.cpu, "get_capabilities", lambda: caps, raising=False)
    monkeypatch.setattr(torch.ops.mkldnn, "_is_mkldnn_bf16_supported", lambda: True,
                        raising=False)
    assert bf16_supported("cpu") is native
    assert resolve_precision("auto", "cpu") == ("bf16" if native else "fp32")
