"""Ray's GPU ids -> a wgpu adapter, by PCI bus id (synthetic lists: no GPU needed)."""

import pytest

from quadtune.ray import cuda_visible_bus_ids, gpu_adapter_index, normalize_bus_id

SMI = [  # nvidia-smi: index (PCI order), name, pci.bus_id, uuid
    ("0", "NVIDIA A100", "00000000:1A:00.0", "GPU-aaaa"),
    ("1", "NVIDIA A100", "00000000:3B:00.0", "GPU-bbbb"),
    ("2", "NVIDIA T4", "00000000:5E:00.0", "GPU-cccc"),
]
ADAPTERS = [  # wgpu: index, name, backend, pci_bus_id (identical cards share a name)
    {"index": 0, "name": "NVIDIA A100", "backend": "Gl", "device_type": "DiscreteGpu", "pci_bus_id": ""},
    {"index": 1, "name": "NVIDIA A100", "backend": "Vulkan", "device_type": "DiscreteGpu", "pci_bus_id": "0000:3b:00.0"},
    {"index": 2, "name": "NVIDIA A100", "backend": "Vulkan", "device_type": "DiscreteGpu", "pci_bus_id": "0000:1a:00.0"},
    {"index": 3, "name": "NVIDIA T4", "backend": "Vulkan", "device_type": "DiscreteGpu", "pci_bus_id": "0000:5e:00.0"},
    {"index": 4, "name": "llvmpipe", "backend": "Vulkan", "device_type": "Cpu", "pci_bus_id": ""},
]


def test_bus_ids_compare_across_spellings():
    assert normalize_bus_id("00000000:3B:00.0") == normalize_bus_id("0000:3b:00.0") == (0, 0x3B, 0, 0)


def test_uuids_map_exactly_whatever_the_order():
    assert cuda_visible_bus_ids("GPU-cccc,GPU-aaaa", SMI, None) == ["00000000:5E:00.0", "00000000:1A:00.0"]
    with pytest.raises(ValueError, match="does not list"):
        cuda_visible_bus_ids("GPU-dddd", SMI, None)


def test_indices_are_pci_order_only_when_cuda_is_told_so():
    assert cuda_visible_bus_ids("1", SMI, "PCI_BUS_ID") == ["00000000:3B:00.0"]
    # Mixed models, CUDA's default FASTEST_FIRST order: refused, not guessed.
    with pytest.raises(ValueError, match="CUDA_DEVICE_ORDER=PCI_BUS_ID"):
        cuda_visible_bus_ids("1", SMI, None)
    # Identical cards: fastest-first ties keep PCI order.
    assert cuda_visible_bus_ids("1", SMI[:2], None) == ["00000000:3B:00.0"]
    assert cuda_visible_bus_ids("", SMI, None) == [] and cuda_visible_bus_ids(None, SMI, None) == []
    with pytest.raises(ValueError, match="not one of the 3"):
        cuda_visible_bus_ids("7", SMI, "PCI_BUS_ID")


def test_the_adapter_is_the_one_on_that_bus_never_the_first_of_that_name():
    # GPU 0 in PCI order is bus 1a: wgpu lists it third, behind its twin.
    assert gpu_adapter_index("00000000:1A:00.0", ADAPTERS) == 2
    assert gpu_adapter_index("00000000:3B:00.0", ADAPTERS) == 1
    assert gpu_adapter_index(cuda_visible_bus_ids("GPU-cccc", SMI, None)[0], ADAPTERS) == 3
    with pytest.raises(ValueError, match="no wgpu adapter on PCI bus"):
        gpu_adapter_index("0000:99:00.0", ADAPTERS)


def test_vulkan_is_preferred_when_one_gpu_is_listed_twice():
    both = [dict(ADAPTERS[1], index=0, backend="Gl"), dict(ADAPTERS[1], index=5)]
    assert gpu_adapter_index("0000:3b:00.0", both) == 5
