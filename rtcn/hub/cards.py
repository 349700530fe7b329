"""The card templates in rtcn/hub/templates/ (package data, so a wheel install has them), rendered strictly
(a figure missing from the context is an error), and the citations every card carries.

The top-level dataset_cards/ holds links to these files, for readers of the repository.
"""

from typing import Any

import jinja2

TEMPLATES_PACKAGE = "rtcn.hub"
TEMPLATES_DIR = "templates"

CITATIONS = """\
@inproceedings{sermanet2018tcn,
  title     = {Time-Contrastive Networks: Self-Supervised Learning from Video},
  author    = {Sermanet, Pierre and Lynch, Corey and Chebotar, Yevgen and Hsu, Jasmine and Jang, Eric and
               Schaal, Stefan and Levine, Sergey},
  booktitle = {IEEE International Conference on Robotics and Automation (ICRA)},
  year      = {2018},
  url       = {https://arxiv.org/abs/1704.06888}
}

@article{zhu2020robosuite,
  title   = {robosuite: A Modular Simulation Framework and Benchmark for Robot Learning},
  author  = {Zhu, Yuke and Wong, Josiah and Mandlekar, Ajay and Mart{\\'i}n-Mart{\\'i}n, Roberto and
             Joshi, Abhishek and Nasiriany, Soroush and Zhu, Yifeng},
  journal = {arXiv preprint arXiv:2009.12293},
  year    = {2020}
}

@misc{cadene2024lerobot,
  title        = {LeRobot: State-of-the-art Machine Learning for Real-World Robotics in Pytorch},
  author       = {Cadene, Remi and Alibert, Simon and Soare, Alexander and Gallouedec, Quentin and
                  Zouitine, Adil and Palma, Steven and Kooijmans, Pepijn and Aractingi, Michel and
                  Shukor, Mustafa and Aubakirova, Dana and Russi, Martino and Capuano, Francesco and
                  Pascal, Caroline and Choghari, Jade and Moss, Jess and Wolf, Thomas},
  howpublished = {\\url{https://github.com/huggingface/lerobot}},
  year         = {2024}
}"""


def render(template: str, **context: Any) -> str:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader(TEMPLATES_PACKAGE, TEMPLATES_DIR),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    return env.get_template(template).render(**context)
